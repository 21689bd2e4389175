use p3d::controller::{Params, Preset};
use p3d::scenario::{run_scenario, ScenarioConfig, SonarChoice};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let t0: f64 = a[4].parse().unwrap();
    let t1: f64 = a[5].parse().unwrap();
    let mut cfg = ScenarioConfig::new(&a[1], SonarChoice::parse(&a[2]).unwrap(), Params::preset(Preset::parse(&a[3]).unwrap()));
    cfg.duration_s = t1 + 1.0;

    for kv in a.iter().skip(6) { cfg.params.set(kv).unwrap(); }
    let _ = run_scenario(&cfg, &mut |st| {
        if st.t_s >= t0 && st.t_s <= t1 {
            let r: Vec<String> = [4u8,5,6,7,8,9].iter().map(|n| {
                let s = st.sonar.iter().find(|s| s.number == *n).unwrap();
                format!("{}:{:.0}{}", n, s.range_mm.unwrap_or(-1.0), if s.fresh {"*"} else {""})
            }).collect();
            let tp = format!("{:.0},{:.0},{:.0}", st.pose.x_mm + 6000.0, st.pose.y_mm + 6000.0, st.pose.th_deg);
            println!("{:.2} true[{}] {}", st.t_s, tp, r.join(" "));
        }
    });
}
