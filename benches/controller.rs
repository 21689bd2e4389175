//! Per-cycle controller cost, side by side: building the perception from a client state,
//! one full cycle of the `fixed` preset (seven behaviours, resolver, command conversion) and
//! of the `thesis` preset, and writing the cycle's trace line, on a robot following a wall
//! with all 16 transducers read. The simulator does ~330× real time per robot in debug;
//! this shows what the controller adds per 100 ms cycle.
//!
//! The "full memory" cycles feed a minute of SIPs that each bring all 16 readings, so the
//! echo memory and the safety layer work on about 480 remembered echoes.
//!
//! `cargo bench -p p3d --bench controller`.

use criterion::{criterion_group, criterion_main, Criterion};
use p3d::controller::{Controller, Params, Perception, Scripted};

fn following() -> Perception {
    let mut s = Scripted::at(1000.0, 650.0, 0.0, 10.0).moving(200.0, 0.0);
    for (n, r) in [
        (0, 3000.0),
        (1, 3500.0),
        (2, 4000.0),
        (3, 2500.0),
        (4, 2500.0),
        (5, 5000.0),
        (6, 5000.0),
        (7, 514.0),
        (8, 514.0),
        (9, 5000.0),
        (10, 4000.0),
        (11, 3000.0),
        (12, 3000.0),
        (13, 4000.0),
        (14, 3500.0),
        (15, 3000.0),
    ] {
        s = s.sonar(n, r);
    }
    s.build()
}

fn bench(c: &mut Criterion) {
    let p = following();
    let mut g = c.benchmark_group("controller");
    let defaults = [1500.0, 300.0, 300.0, 150.0, 100.0, 100.0];
    for (name, params) in [("fixed", Params::fixed()), ("thesis", Params::thesis())] {
        let mut ctl = Controller::from_params(&params);
        ctl.set_defaults(defaults);
        let mut t = 10.0;
        g.bench_function(format!("cycle {name}"), |b| {
            b.iter(|| {
                let mut q = p.clone();
                t += 0.1;
                q.t_s = t;
                std::hint::black_box(ctl.cycle(&q))
            })
        });
    }
    // The worst case for the echo memory and the safety layer: every SIP brings all 16
    // readings (MobileSim does this), so the memory holds 3 s of them (~480 points).
    let drive: Vec<Perception> = (0..600)
        .map(|k| {
            let t = 10.0 + 0.1 * f64::from(k);
            let mut s =
                Scripted::at(1000.0 + 20.0 * f64::from(k), 650.0, 0.0, t).moving(200.0, 0.0);
            for n in 0..16u8 {
                let r = if n == 7 || n == 8 {
                    514.0
                } else {
                    1500.0 + 100.0 * f64::from(n)
                };
                s = s.sonar(n, r);
            }
            s.build()
        })
        .collect();
    for (name, params) in [("fixed", Params::fixed()), ("thesis", Params::thesis())] {
        let fresh = || {
            let mut c = Controller::from_params(&params);
            c.set_defaults(defaults);
            c
        };
        let mut ctl = fresh();
        let mut i = 0;
        g.bench_function(format!("cycle {name}, full memory"), |b| {
            b.iter(|| {
                if i == drive.len() {
                    ctl = fresh();
                    i = 0;
                }
                let c = ctl.cycle(&drive[i]);
                i += 1;
                std::hint::black_box(c)
            })
        });
    }
    g.bench_function("perception clone", |b| {
        b.iter(|| std::hint::black_box(p.clone()))
    });
    let mut ctl = Controller::from_params(&Params::fixed());
    let cycle = ctl.cycle(&p);
    g.bench_function("trace line", |b| {
        b.iter(|| std::hint::black_box(serde_json::to_vec(&cycle).map(|v| v.len())))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
