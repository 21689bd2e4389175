//! Serial mode: the simulator behind a pseudo-terminal, so a client sees a robot on a serial
//! port (`p3d sim --serial PATH` creates PATH as a link to the pty's device).
//!
//! It behaves like ARCOS firmware on its HOST port: motors start disabled, the session
//! survives a client that vanishes (SIPs keep flowing until CLOSE), and HOSTBAUD changes the
//! line speed. A pty has no real line speed, so the notional one is emulated: when the rate
//! the client has set on its end differs from the robot's, every byte in either direction is
//! turned into noise, as a real UART at the wrong rate produces framing garbage.

use std::path::{Path, PathBuf};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_serial::{SerialPort, SerialStream};

use crate::core::RobotIndex;
use crate::server::Simulator;
use crate::session::SessionKind;

/// Why serial mode could not start.
#[derive(Debug, thiserror::Error)]
pub enum SerialError {
    /// No pseudo-terminal.
    #[error("cannot open a pseudo-terminal: {0}")]
    Pty(#[from] tokio_serial::Error),
    /// The link could not be created.
    #[error("cannot create the serial link {path}: {source}")]
    Link {
        /// Where.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Something that is not a link is in the way.
    #[error("{0} exists and is not a symbolic link; refusing to replace it")]
    Occupied(PathBuf),
    /// The pty failed.
    #[error("pseudo-terminal I/O: {0}")]
    Io(#[from] std::io::Error),
}

/// A robot on a pseudo-terminal.
pub struct SerialRobot {
    master: SerialStream,
    link: PathBuf,
    device: String,
    robot: RobotIndex,
    line_baud: u32,
}

impl SerialRobot {
    /// Opens a pty, links `link` to its device and adds a firmware-flavoured robot whose line
    /// runs at `baud`.
    pub fn open(sim: &Simulator, link: &Path, baud: u32) -> Result<SerialRobot, SerialError> {
        let (master, slave) = SerialStream::pair()?;
        let device = slave.name().unwrap_or_default();
        // Not kept open: a client's exclusive open (flock + TIOCEXCL, what serial libraries
        // do by default) must succeed, and on Linux the master reads the line's settings.
        drop(slave);
        replace_link(link, &device)?;
        let robot = sim.add_robot(SessionKind::Firmware);
        sim.with_core(|c| c.attach(robot))
            .map_err(|e| SerialError::Io(std::io::Error::other(e.to_string())))?;
        Ok(SerialRobot {
            master,
            link: link.to_path_buf(),
            device,
            robot,
            line_baud: baud,
        })
    }

    /// The pty device the link points to.
    pub fn device(&self) -> &str {
        &self.device
    }

    /// The robot's index.
    pub fn robot(&self) -> RobotIndex {
        self.robot
    }

    /// The client's end (for tests that open the slave directly).
    pub fn link(&self) -> &Path {
        &self.link
    }

    /// Moves bytes until the simulation stops; removes the link at the end.
    pub async fn run(mut self, sim: Simulator) -> Result<(), SerialError> {
        let waker = std::sync::Arc::new(tokio::sync::Notify::new());
        sim.register_waker(self.robot, std::sync::Arc::clone(&waker));
        let cancel = sim.cancelled();
        let mut buf = vec![0u8; 4096];
        let mut noise = Noise(0x9E37_79B9_7F4A_7C15);
        let mut out = Vec::new();
        let result = loop {
            let matched = self.client_baud() == Some(self.line_baud);
            out.clear();
            sim.with_core(|c| c.take_output_into(self.robot, &mut out));
            if !out.is_empty() {
                if !matched {
                    noise.garble(&mut out);
                }
                // Nobody reading the line: the bytes go nowhere, as on a real UART.
                let w =
                    tokio::time::timeout(Duration::from_millis(50), self.master.write_all(&out));
                if let Ok(Err(e)) = w.await {
                    break Err(SerialError::Io(e));
                }
            }
            if let Some(b) = sim.with_core(|c| c.take_baud_change(self.robot)) {
                tracing::info!(baud = b, "HOSTBAUD: line speed changed");
                self.line_baud = b;
            }
            tokio::select! {
                n = self.master.read(&mut buf) => match n {
                    Ok(0) => {
                        // No client has the line open; poll again shortly.
                        tokio::time::sleep(Duration::from_millis(10)).await;
                    }
                    Ok(n) => {
                        let mut bytes = buf.get(..n).unwrap_or_default().to_vec();
                        if self.client_baud() != Some(self.line_baud) {
                            noise.garble(&mut bytes);
                        }
                        sim.with_core(|c| c.feed(self.robot, &bytes));
                    }
                    // EIO: no client has the line open (yet, or any more); the line stays.
                    Err(e) if e.raw_os_error() == Some(5) => {
                        tokio::time::sleep(Duration::from_millis(10)).await;
                    }
                    Err(e) => break Err(SerialError::Io(e)),
                },
                _ = waker.notified() => {}
                _ = cancel.cancelled() => break Ok(()),
            }
        };
        sim.unregister_waker(self.robot);
        let _ = std::fs::remove_file(&self.link);
        result
    }

    /// The rate the client has set on its end of the line (Linux reports the slave's
    /// settings through the master).
    fn client_baud(&self) -> Option<u32> {
        self.master.baud_rate().ok()
    }
}

/// Replaces a symlink at `link` (but nothing else) with one to `target`.
fn replace_link(link: &Path, target: &str) -> Result<(), SerialError> {
    match std::fs::symlink_metadata(link) {
        Ok(m) if m.file_type().is_symlink() => {
            std::fs::remove_file(link).map_err(|source| SerialError::Link {
                path: link.to_path_buf(),
                source,
            })?;
        }
        Ok(_) => return Err(SerialError::Occupied(link.to_path_buf())),
        Err(_) => {}
    }
    std::os::unix::fs::symlink(target, link).map_err(|source| SerialError::Link {
        path: link.to_path_buf(),
        source,
    })
}

/// Deterministic noise for garbled bytes (a splitmix64 stream).
struct Noise(u64);

impl Noise {
    fn garble(&mut self, bytes: &mut [u8]) {
        for b in bytes {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            // Never produce the sync byte, so garbage cannot start a frame.
            *b = match (z >> 56) as u8 {
                0xFA => 0x55,
                x => x,
            };
        }
    }
}
