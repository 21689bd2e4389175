//! The async shell around [`SimCore`]: the clock, TCP listeners, in-process connections.
//!
//! One task ticks the physics at `step / speed` intervals of tokio time; one task per client
//! moves bytes between its transport and the core. The core sits behind a mutex that is only
//! held for the few microseconds of a step or of feeding one read, never across an `.await`.
//! Under `tokio::time::pause()` the whole simulation is deterministic and runs as fast as the
//! CPU allows; in-process clients ([`Simulator::connect_in_process`]) use an in-memory pipe
//! so that paused time never races ahead of data in flight.
//!
//! After a step the clock wakes only the client tasks the step gave output or a close
//! ([`SimCore::take_ready`]); a task takes what its own reads produced itself. A client that
//! stops reading cannot hold its task (and robot) in a write for ever: once its session
//! closes it, it is dropped.

use std::collections::HashMap;
use std::future::Future;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt, DuplexStream};
use tokio::net::TcpListener;
use tokio::sync::Notify;
use tokio::task::JoinHandle;
use tokio_util::sync::CancellationToken;

use crate::config::SimConfig;
use crate::core::{AttachError, RobotIndex, SimCore};
use crate::maps::{load_requested, MapLoadError, MapRequest};
use crate::session::SessionKind;
use crate::world::World;

struct Shared {
    core: SimCore,
    wakers: HashMap<RobotIndex, Arc<Notify>>,
}

/// A running simulation.
#[derive(Clone)]
pub struct Simulator {
    shared: Arc<Mutex<Shared>>,
    cancel: CancellationToken,
    ticker: Arc<Mutex<Option<JoinHandle<()>>>>,
}

/// Why a client could not be served.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The robot is taken.
    #[error(transparent)]
    Attach(#[from] AttachError),
    /// Socket trouble.
    #[error("client I/O: {0}")]
    Io(#[from] std::io::Error),
}

impl Simulator {
    /// Starts the clock of a new simulation on the current tokio runtime.
    pub fn start(cfg: SimConfig, world: World) -> Simulator {
        let step = cfg.step;
        let speed = cfg.speed;
        let sim = Simulator {
            shared: Arc::new(Mutex::new(Shared {
                core: SimCore::new(cfg, world),
                wakers: HashMap::new(),
            })),
            cancel: CancellationToken::new(),
            ticker: Arc::new(Mutex::new(None)),
        };
        let handle = tokio::spawn(tick(sim.clone(), step, speed));
        if let Ok(mut t) = sim.ticker.lock() {
            *t = Some(handle);
        }
        sim
    }

    fn lock(&self) -> MutexGuard<'_, Shared> {
        // A panic while holding the lock would be a bug; the state is still usable.
        self.shared.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Runs `f` on the core (inspection, scripted scenarios). Keep it short: the clock waits.
    pub fn with_core<R>(&self, f: impl FnOnce(&mut SimCore) -> R) -> R {
        f(&mut self.lock().core)
    }

    /// Adds a robot (MobileSim or firmware flavour) and returns its index.
    pub fn add_robot(&self, kind: SessionKind) -> RobotIndex {
        self.lock().core.add_robot(kind, false)
    }

    /// A token that is cancelled when the simulation stops.
    pub fn cancelled(&self) -> CancellationToken {
        self.cancel.clone()
    }

    /// Stops the clock and every client task.
    pub async fn shutdown(&self) {
        self.cancel.cancel();
        let handle = self.ticker.lock().ok().and_then(|mut t| t.take());
        if let Some(h) = handle {
            let _ = h.await;
        }
    }

    /// Registers a task to be woken when robot `i` has output (serial mode).
    pub fn register_waker(&self, i: RobotIndex, waker: Arc<Notify>) {
        self.lock().wakers.insert(i, waker);
    }

    /// Undoes [`Simulator::register_waker`].
    pub fn unregister_waker(&self, i: RobotIndex) {
        self.lock().wakers.remove(&i);
    }

    /// The exit code a client requested with SIM_EXIT, if any.
    pub fn exit_requested(&self) -> Option<i32> {
        self.lock().core.exit_requested()
    }

    /// Serves one client over any byte stream, attached to robot `robot` (or to a new robot
    /// created for it and removed when it leaves, when `None`). Returns when the client
    /// leaves, the session closes it, or the simulation stops.
    pub async fn serve<S>(&self, stream: S, robot: Option<RobotIndex>) -> Result<(), ServeError>
    where
        S: AsyncRead + AsyncWrite + Unpin,
    {
        let (rd, wr) = tokio::io::split(stream);
        self.serve_halves(rd, wr, robot).await
    }

    /// [`Simulator::serve`] for a TCP client, on the socket's own halves (no lock shared
    /// between reading and writing: a thousand clients send ten SIPs a second each).
    pub async fn serve_tcp(
        &self,
        stream: tokio::net::TcpStream,
        robot: Option<RobotIndex>,
    ) -> Result<(), ServeError> {
        let (rd, wr) = stream.into_split();
        self.serve_halves(rd, wr, robot).await
    }

    async fn serve_halves<R, W>(
        &self,
        rd: R,
        wr: W,
        robot: Option<RobotIndex>,
    ) -> Result<(), ServeError>
    where
        R: AsyncRead + Unpin,
        W: AsyncWrite + Unpin,
    {
        let (index, generation, waker) = {
            let mut g = self.lock();
            let index = match robot {
                Some(i) => i,
                None => g.core.try_add_robot(SessionKind::MobileSim, true)?,
            };
            let generation = match g.core.attach(index) {
                Ok(n) => n,
                Err(e) => {
                    if robot.is_none() {
                        g.core.detach(index);
                    }
                    return Err(e.into());
                }
            };
            let waker = Arc::new(Notify::new());
            // A client this one displaced wakes up, sees it is no longer the robot's, and goes.
            if let Some(old) = g.wakers.insert(index, Arc::clone(&waker)) {
                old.notify_one();
            }
            (index, generation, waker)
        };
        let result = self.pump(rd, wr, index, generation, &waker).await;
        let mut g = self.lock();
        if g.core.generation(index) == Some(generation) {
            g.wakers.remove(&index);
            g.core.detach(index);
        }
        result.map_err(ServeError::from)
    }

    async fn pump<R, W>(
        &self,
        mut rd: R,
        mut wr: W,
        index: RobotIndex,
        generation: u64,
        waker: &Notify,
    ) -> std::io::Result<()>
    where
        R: AsyncRead + Unpin,
        W: AsyncWrite + Unpin,
    {
        let mut buf = vec![0u8; 4096];
        // What goes to the client, copied out of the core under the lock: one buffer for the
        // whole connection.
        let mut out = Vec::new();
        // Made once: registering with the token on every packet would cost more than the
        // packet.
        let cancelled = self.cancel.cancelled();
        tokio::pin!(cancelled);
        loop {
            out.clear();
            let (closing, displaced) = {
                let mut g = self.lock();
                if g.core.generation(index) != Some(generation) {
                    (None, true)
                } else {
                    g.core.take_output_into(index, &mut out);
                    (g.core.closing(index), false)
                }
            };
            if displaced {
                tracing::debug!(robot = index, "connection displaced by a new client");
                let _ = wr.shutdown().await;
                return Ok(());
            }
            if !out.is_empty() {
                // As the client takes it; but a client that stops reading would hold this
                // write, and so its robot, for ever: once the session closes it (its outbox
                // overflowed, say) or a new client displaces it, or the simulation stops,
                // what is left gets `FLUSH_GRACE` to go out.
                let write = wr.write_all(&out);
                tokio::pin!(write);
                let mut give_up: Option<tokio::time::Instant> = None;
                loop {
                    let grace = async {
                        match give_up {
                            Some(t) => tokio::time::sleep_until(t).await,
                            None => std::future::pending().await,
                        }
                    };
                    tokio::select! {
                        biased;
                        done = &mut write => break done?,
                        _ = waker.notified(), if give_up.is_none() => {
                            let g = self.lock();
                            if g.core.generation(index) != Some(generation)
                                || g.core.closing(index).is_some()
                            {
                                give_up = Some(tokio::time::Instant::now() + FLUSH_GRACE);
                            }
                        }
                        _ = &mut cancelled, if give_up.is_none() => {
                            give_up = Some(tokio::time::Instant::now() + FLUSH_GRACE);
                        }
                        _ = grace => {
                            tracing::debug!(robot = index, "client does not take its packets; dropped");
                            return Ok(());
                        }
                    }
                }
                wr.flush().await?;
            }
            if let Some(why) = closing {
                tracing::debug!(robot = index, why, "connection closed by the session");
                let _ = wr.shutdown().await;
                return Ok(());
            }
            tokio::select! {
                n = rd.read(&mut buf) => match n {
                    Ok(0) => return Ok(()),
                    Ok(n) => {
                        let mut g = self.lock();
                        if g.core.generation(index) != Some(generation) {
                            continue;
                        }
                        if let Some(bytes) = buf.get(..n) {
                            g.core.feed(index, bytes);
                        }
                    }
                    Err(e) => return Err(e),
                },
                _ = waker.notified() => {}
                _ = &mut cancelled => return Ok(()),
            }
        }
    }

    /// Connects an in-process client: the returned stream is the client's end of an
    /// in-memory pipe to a robot (`None`: a new robot for this client).
    pub fn connect_in_process(&self, robot: Option<RobotIndex>) -> DuplexStream {
        let (client, server) = tokio::io::duplex(64 * 1024);
        let sim = self.clone();
        tokio::spawn(async move {
            if let Err(e) = sim.serve(server, robot).await {
                tracing::warn!(error = %e, "in-process client");
            }
        });
        client
    }
}

/// How long a client's last packets may take to go out once its connection is to close
/// (or the simulation stops) and the client is not taking them, tokio time.
const FLUSH_GRACE: Duration = Duration::from_secs(5);

/// The clock: one physics step per tick, then wake the clients the step gave output.
async fn tick(sim: Simulator, step: f64, speed: f64) {
    let map_dirs = sim.lock().core.config().map_dirs.clone();
    let flat_out = speed <= 0.0;
    let period = Duration::from_secs_f64(if flat_out { step } else { step / speed }.max(1e-6));
    let mut iv = tokio::time::interval(period);
    iv.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Burst);
    // The robots whose clients a step gave something, and those clients' wakers: reused.
    let (mut ready, mut wake) = (Vec::new(), Vec::new());
    loop {
        if flat_out {
            tokio::select! {
                _ = tokio::task::yield_now() => {}
                _ = sim.cancel.cancelled() => return,
            }
        } else {
            tokio::select! {
                _ = iv.tick() => {}
                _ = sim.cancel.cancelled() => return,
            }
        }
        let (exit, loads) = {
            let mut g = sim.lock();
            g.core.step();
            let loads = g.core.take_map_requests();
            // Only the clients given output or a close: not a sweep of every client.
            g.core.take_ready(&mut ready);
            wake.extend(
                ready
                    .drain(..)
                    .filter_map(|i| g.wakers.get(&i))
                    .map(Arc::clone),
            );
            (g.core.exit_requested(), loads)
        };
        for w in wake.drain(..) {
            w.notify_one();
        }
        for req in loads {
            spawn_map_load(&sim, req, map_dirs.clone());
        }
        if exit.is_some() {
            // SIM_EXIT: MobileSim waits 1.5 s so the reply gets out, then exits.
            tokio::time::sleep(Duration::from_millis(1500)).await;
            sim.cancel.cancel();
            return;
        }
    }
}

/// Reads a SIM_CTRL map on a blocking thread, so the clock keeps ticking (and every robot
/// keeps running on the old map) however long the file takes; then installs it.
fn spawn_map_load(sim: &Simulator, req: MapRequest, dirs: Vec<std::path::PathBuf>) {
    let sim = sim.clone();
    tokio::spawn(async move {
        let path = req.path.clone();
        let read = tokio::task::spawn_blocking(move || load_requested(&path, &dirs)).await;
        let loaded = read.unwrap_or_else(|e| {
            Err(MapLoadError::Io {
                path: req.path.clone(),
                reason: format!("the loader failed: {e}"),
            })
        });
        sim.lock().core.finish_map_load(req, loaded);
    });
}

/// How `run` serves its listeners.
pub enum Listeners {
    /// One robot per listener (MobileSim's `-r`): base port, base + 1, …
    Robots(Vec<TcpListener>),
    /// Any number of clients on one port, a robot each (MobileSim's `-R`).
    Factory(TcpListener),
}

/// Serves TCP clients until `shutdown` completes or a client sends SIM_EXIT. Returns the
/// SIM_EXIT code, if any. Listeners are already bound, so tests can bind port 0.
pub async fn run(
    listeners: Listeners,
    cfg: SimConfig,
    world: World,
    shutdown: impl Future<Output = ()>,
) -> Option<i32> {
    let sim = Simulator::start(cfg, world);
    let accept_tasks = spawn_listeners(&sim, listeners);
    let cancel = sim.cancelled();
    tokio::select! {
        _ = shutdown => {}
        _ = cancel.cancelled() => {}
    }
    let code = sim.exit_requested();
    sim.shutdown().await;
    for t in accept_tasks {
        t.abort();
    }
    code
}

/// Starts accepting clients on the listeners (adding one robot per robot listener).
pub fn spawn_listeners(sim: &Simulator, listeners: Listeners) -> Vec<JoinHandle<()>> {
    let mut tasks = Vec::new();
    match listeners {
        Listeners::Robots(ls) => {
            for l in ls {
                let index = sim.add_robot(SessionKind::MobileSim);
                tasks.push(tokio::spawn(accept_loop(sim.clone(), l, Some(index))));
            }
        }
        Listeners::Factory(l) => tasks.push(tokio::spawn(accept_loop(sim.clone(), l, None))),
    }
    tasks
}

async fn accept_loop(sim: Simulator, listener: TcpListener, robot: Option<RobotIndex>) {
    let cancel = sim.cancelled();
    loop {
        let accepted = tokio::select! {
            a = listener.accept() => a,
            _ = cancel.cancelled() => return,
        };
        match accepted {
            Ok((stream, peer)) => {
                let _ = stream.set_nodelay(true);
                tracing::info!(%peer, ?robot, "client connected");
                let sim = sim.clone();
                tokio::spawn(async move {
                    match sim.serve_tcp(stream, robot).await {
                        Ok(()) => tracing::info!(%peer, "client left"),
                        Err(e) => tracing::info!(%peer, error = %e, "client refused or lost"),
                    }
                });
            }
            Err(e) => {
                // Out of file descriptors and the like: wait a little instead of spinning.
                tracing::warn!(error = %e, "accept failed");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    }
}
