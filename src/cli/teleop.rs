//! `p3d teleop TARGET`: drive with the arrow keys. Motors are enabled at start and disabled
//! (and the robot closed) at exit, whatever the exit.

use std::io::{IsTerminal, Write};
use std::time::Duration;

use clap::Args;
use crossterm::event::{Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use tokio::sync::mpsc;

use super::connect::{runtime, LinkArgs, Staged};
use super::status::status_line;
use super::validate::Bound;
use super::CliError;

/// Arguments of `p3d teleop`.
#[derive(Debug, Args)]
pub struct TeleopArgs {
    #[command(flatten)]
    pub link: LinkArgs,
    /// Speed step per key press, mm/s.
    #[arg(long, default_value_t = 100.0)]
    pub step: f64,
    /// Turn-rate step per key press, deg/s.
    #[arg(long, default_value_t = 10.0)]
    pub turn_step: f64,
    /// Top speed, mm/s.
    #[arg(long, default_value_t = 600.0)]
    pub max_speed: f64,
}

/// Restores the terminal however teleop ends.
struct RawMode;

impl RawMode {
    fn on() -> Result<Self, CliError> {
        crossterm::terminal::enable_raw_mode().map_err(|e| CliError::Setup {
            what: "the terminal in raw mode",
            source: e,
        })?;
        Ok(Self)
    }
}

impl Drop for RawMode {
    fn drop(&mut self) {
        let _ = crossterm::terminal::disable_raw_mode();
    }
}

enum Key {
    Up,
    Down,
    Left,
    Right,
    Stop,
    Quit,
}

fn key(e: KeyEvent) -> Option<Key> {
    if e.kind == KeyEventKind::Release {
        return None;
    }
    Some(match e.code {
        KeyCode::Up | KeyCode::Char('w') => Key::Up,
        KeyCode::Down | KeyCode::Char('s') => Key::Down,
        KeyCode::Left | KeyCode::Char('a') => Key::Left,
        KeyCode::Right | KeyCode::Char('d') => Key::Right,
        KeyCode::Char(' ') => Key::Stop,
        KeyCode::Esc | KeyCode::Char('q') => Key::Quit,
        KeyCode::Char('c') if e.modifiers.contains(KeyModifiers::CONTROL) => Key::Quit,
        _ => return None,
    })
}

/// Runs `p3d teleop`.
pub(super) fn run(a: TeleopArgs) -> Result<(), CliError> {
    Bound::positive("--step", 1000.0, " mm/s").check(a.step)?;
    Bound::positive("--turn-step", 100.0, " deg/s").check(a.turn_step)?;
    Bound::positive("--max-speed", 3000.0, " mm/s").check(a.max_speed)?;
    let (target, cfg) = a.link.config()?;
    if !std::io::stdin().is_terminal() {
        return Err(CliError::Other(
            "teleop needs a terminal for the keys, and standard input is not one".into(),
        ));
    }
    let rt = runtime()?;
    let mut staged = Staged::default();
    let record = a.link.stage_record()?.map(|(f, file)| {
        staged.add(Some(f));
        file
    });
    let mut connected = false;
    let r = rt.block_on(async {
        let mut interrupts = super::signals::Interrupts::new()?;
        let robot = a.link.connect(cfg, &target, record).await?;
        connected = true;
        let r = drive(&robot, &a, &mut interrupts).await;
        let _ = robot.stop().await;
        let _ = robot.disable_motors().await;
        let closed = robot.disconnect().await;
        note!("\r\np3d: motors disabled, robot closed");
        r?;
        closed.map_err(CliError::from)
    });
    let kept = staged.finish(connected);
    r.and(kept)
}

async fn drive(
    robot: &crate::client::Robot,
    a: &TeleopArgs,
    interrupts: &mut super::signals::Interrupts,
) -> Result<(), CliError> {
    let other = CliError::from;
    robot.enable_motors().await.map_err(other)?;
    let _raw = RawMode::on()?;
    note_inline!("arrows (or WASD) drive, space stops, q quits\r\n");
    // Keys are read on a plain thread (crossterm blocks) and forwarded.
    let (tx, mut keys) = mpsc::channel(16);
    std::thread::spawn(move || loop {
        match crossterm::event::poll(Duration::from_millis(200)) {
            Ok(true) => match crossterm::event::read() {
                Ok(Event::Key(k)) => {
                    if let Some(k) = key(k) {
                        if tx.blocking_send(k).is_err() {
                            return;
                        }
                    }
                }
                Ok(_) => {}
                Err(_) => return,
            },
            Ok(false) => {
                if tx.is_closed() {
                    return;
                }
            }
            Err(_) => return,
        }
    });
    let (mut v, mut w) = (0.0f64, 0.0f64);
    let mut state = robot.state();
    let mut out = std::io::stderr();
    loop {
        tokio::select! {
            k = keys.recv() => {
                match k {
                    None | Some(Key::Quit) => return Ok(()),
                    Some(Key::Up) => v = (v + a.step).min(a.max_speed),
                    Some(Key::Down) => v = (v - a.step).max(-a.max_speed),
                    Some(Key::Left) => w += a.turn_step,
                    Some(Key::Right) => w -= a.turn_step,
                    Some(Key::Stop) => {
                        v = 0.0;
                        w = 0.0;
                        robot.stop().await.map_err(other)?;
                        continue;
                    }
                }
                robot.set_vel(v).await.map_err(other)?;
                robot.set_rot_vel(w).await.map_err(other)?;
            }
            r = state.changed() => {
                if r.is_err() {
                    return Err(CliError::Other("the connection to the robot has ended".into()));
                }
                let head = format!(" cmd v {v:4.0} w {w:4.0} | ");
                let room = super::status::terminal_width().saturating_sub(head.chars().count());
                let line = status_line(&state.borrow_and_update(), Some(room));
                let _ = write!(out, "\r\x1b[2K{head}{line}");
                let _ = out.flush();
            }
            _ = interrupts.recv() => return Ok(()),
        }
    }
}
