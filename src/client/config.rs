//! Client configuration and the ARIA defaults it mirrors (protocol.md §2.3, §2.5, §2.6, §5.1,
//! §6.1).
//!
//! | what | ARIA | p3d default |
//! |---|---|---|
//! | robot cycle (SIP period when CONFIG has none) | 100 ms | [`aria::CYCLE`] |
//! | connection timeout (no SIP) | 8000 ms | [`ClientConfig::link_timeout`] |
//! | state-reflection refresh | 500 ms | [`ReflectorConfig::refresh`] |
//! | SYNC reply wait | 1000 ms | [`HandshakeTiming::sync_wait`] |
//! | pause between connect steps | 0.8 cycle asked, 70 ms measured in every capture | [`HandshakeTiming::step_gap`] |
//! | sleep after the SYNC2 reply, before OPEN | one cycle asked, 90 ms measured | [`HandshakeTiming::open_delay`] |
//! | window for CLOSEing a robot left open | 200 ms (2 × cycle) | [`HandshakeTiming::close_window`] |
//! | CONFIG wait after OPEN / re-request period | 1000 ms / 200 ms | [`HandshakeTiming::config_wait`] |
//! | HOSTBAUD settle / verification | 10 ms / 900 ms | [`HandshakeTiming::baud_settle`] |
//! | sonar current buffer | 24 readings, 5 s, 5000 mm | [`SonarConfig`] |
//! | sonar cumulative buffer | 64 readings, 15 s, 3000 mm, 50 mm apart | [`SonarConfig`] |

use std::time::Duration;

use p3d_protocol::params::RobotParams;

/// ARIA's constants, named once.
pub mod aria {
    use std::time::Duration;

    /// `ArRobot` cycle time: the SIP period assumed until CONFIG says otherwise.
    pub const CYCLE: Duration = Duration::from_millis(100);
    /// `ArRobot::setConnectionTimeoutTime` default.
    pub const CONNECTION_TIMEOUT: Duration = Duration::from_millis(8000);
    /// `stateReflectionRefreshTime`.
    pub const STATE_REFLECTION_REFRESH: Duration = Duration::from_millis(500);
    /// Handshake gives up after this many SYNC steps.
    pub const MAX_SYNC_TRIES: u32 = 50;
    /// `ArSonarDevice` maximum range, mm.
    pub const SONAR_MAX_RANGE_MM: f64 = 5000.0;
    /// The rates ARIA sends its CLOSE sweep at, in ARIA's order.
    pub const CLOSE_SWEEP_BAUDS: [u32; 5] = [9600, 38400, 115200, 19200, 57600];
    /// ARIA's serial preamble for old radio modems.
    pub const SERIAL_PREAMBLE: &[u8] = b"WMS2\r";
}

/// Handshake timing. The defaults reproduce the timing of the shared ARIA captures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HandshakeTiming {
    /// How long to wait for the reply to one SYNC.
    pub sync_wait: Duration,
    /// Pause between two connect steps (ARIA's blocking-connect loop).
    pub step_gap: Duration,
    /// Pause between the SYNC2 reply and OPEN.
    pub open_delay: Duration,
    /// How long to keep CLOSEing a robot that is still sending SIPs from an earlier session.
    pub close_window: Duration,
    /// How long to wait for CONFIG after OPEN before going on without it.
    pub config_wait: Duration,
    /// Re-request CONFIG at most this often while waiting.
    pub config_resend: Duration,
    /// Pause around the local baud change of a HOSTBAUD switch.
    pub baud_settle: Duration,
    /// After a HOSTBAUD switch, a packet must arrive within this, else the baud is reverted.
    pub baud_verify: Duration,
    /// PULSE period while verifying a HOSTBAUD switch.
    pub baud_pulse: Duration,
    /// Pause after each CLOSE of the serial CLOSE sweep (at least the time the bytes take).
    pub sweep_gap: Duration,
}

impl Default for HandshakeTiming {
    fn default() -> Self {
        Self {
            sync_wait: Duration::from_millis(1000),
            step_gap: Duration::from_millis(70),
            open_delay: Duration::from_millis(90),
            close_window: Duration::from_millis(200),
            config_wait: Duration::from_millis(1000),
            config_resend: Duration::from_millis(200),
            baud_settle: Duration::from_millis(10),
            baud_verify: Duration::from_millis(900),
            baud_pulse: Duration::from_millis(100),
            sweep_gap: Duration::from_millis(3),
        }
    }
}

/// Serial-only handshake settings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SerialHandshake {
    /// The rate the port was opened at (`--baud`).
    pub baud: u32,
    /// Rates to retry the whole handshake at when nothing answered at `baud` (a previous
    /// run may have left the robot at another rate). `baud` itself is skipped.
    pub sweep: Vec<u32>,
    /// Send ARIA's `WMS2\r` modem preamble first.
    pub preamble: bool,
    /// At the swept rates, give up after this many silent SYNC waits (a robot at the right
    /// rate answers the first SYNC0 or is seen sending SIPs). The configured rate gets
    /// ARIA's full schedule.
    pub sweep_silent_limit: u32,
}

impl SerialHandshake {
    /// ARIA's behaviour plus p3d's sweep over the five ARCOS rates.
    pub fn new(baud: u32) -> Self {
        Self {
            baud,
            sweep: p3d_protocol::units::BAUD_RATES.to_vec(),
            preamble: true,
            sweep_silent_limit: 2,
        }
    }
}

/// Handshake settings.
#[derive(Debug, Clone, PartialEq)]
pub struct HandshakeConfig {
    /// Serial link settings; `None` for TCP and other byte streams.
    pub serial: Option<SerialHandshake>,
    /// ARIA's "try harder" rules (CLOSE a robot left open, OPEN to dislodge, CLOSE sweep).
    /// On by default, as in `ArRobotConnector`.
    pub try_harder: bool,
    /// Timing.
    pub timing: HandshakeTiming,
    /// Rate to switch a serial link to when CONFIG reports AUTOBAUD = 2: `None` takes the
    /// parameter file's `SwitchToBaudRate` (38400 on a P3-DX), `Some(0)` never switches.
    pub switch_baud: Option<u32>,
    /// Parameters to use instead of the embedded set chosen by the SYNC2 subclass.
    pub params: Option<RobotParams>,
}

impl Default for HandshakeConfig {
    fn default() -> Self {
        Self {
            serial: None,
            try_harder: true,
            timing: HandshakeTiming::default(),
            switch_baud: None,
            params: None,
        }
    }
}

/// Keep-alive settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReflectorConfig {
    /// Re-send the motion state (and PULSE when idle) this often.
    pub refresh: Duration,
}

impl Default for ReflectorConfig {
    fn default() -> Self {
        Self {
            refresh: aria::STATE_REFLECTION_REFRESH,
        }
    }
}

/// Sonar buffer settings (ARIA's `ArSonarDevice` defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SonarConfig {
    /// Readings farther than this from the robot centre never enter the current buffer, mm.
    pub max_range_mm: f64,
    /// Capacity of the current buffer.
    pub current_capacity: usize,
    /// Readings older than this leave the current buffer.
    pub current_max_age: Duration,
    /// Capacity of the cumulative buffer.
    pub cumulative_capacity: usize,
    /// Readings older than this leave the cumulative buffer.
    pub cumulative_max_age: Duration,
    /// Readings farther than this from the robot centre never enter the cumulative buffer, mm.
    pub cumulative_max_range_mm: f64,
    /// A reading this close to one already in the cumulative buffer replaces it, mm.
    pub cumulative_min_spacing_mm: f64,
}

impl Default for SonarConfig {
    fn default() -> Self {
        Self {
            max_range_mm: aria::SONAR_MAX_RANGE_MM,
            current_capacity: 24,
            current_max_age: Duration::from_secs(5),
            cumulative_capacity: 64,
            cumulative_max_age: Duration::from_secs(15),
            cumulative_max_range_mm: 3000.0,
            cumulative_min_spacing_mm: 50.0,
        }
    }
}

/// How to retry after the link is lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReconnectPolicy {
    /// First pause before reconnecting.
    pub initial_backoff: Duration,
    /// The pause doubles after every failed attempt up to this.
    pub max_backoff: Duration,
    /// Give up after this many failed attempts in a row (`None`: never).
    pub max_attempts: Option<u32>,
}

impl Default for ReconnectPolicy {
    fn default() -> Self {
        Self {
            initial_backoff: Duration::from_millis(500),
            max_backoff: Duration::from_secs(8),
            max_attempts: None,
        }
    }
}

/// Everything the client can be told.
#[derive(Debug, Clone, PartialEq)]
pub struct ClientConfig {
    /// Handshake.
    pub handshake: HandshakeConfig,
    /// The link counts as lost when no SIP arrived for this long (ARIA: 8 s).
    pub link_timeout: Duration,
    /// A write to the robot that has not finished after this long is cut off and the link
    /// counts as broken (a serial port whose flow control never clears, a peer that stopped
    /// reading); 2 s.
    pub write_timeout: Duration,
    /// Keep-alive.
    pub reflector: ReflectorConfig,
    /// Sonar buffers.
    pub sonar: SonarConfig,
    /// Ask a simulator for laser scans (SIM_LRF_ENABLE 1) after connecting.
    pub laser: bool,
    /// Ask a simulator for SIMSTAT before every SIP (SIM_STAT 2) after connecting.
    pub true_pose: bool,
    /// Ask a simulator for its SIMINFO (SIM_CTRL 6) once after connecting: `p3d sim` says
    /// there which sonar model it runs, and a recording then holds the answer for the mapper.
    /// ARIA does not send it (`replay --verify` turns it off).
    pub sim_info: bool,
    /// Ask for encoder packets (ENCODER 2) after connecting.
    pub encoders: bool,
    /// Reconnect after a lost link; `None` ends the connection instead.
    pub reconnect: Option<ReconnectPolicy>,
    /// On disconnect, stop the wheels (VEL 0, RVEL 0) before ENABLE 0 and CLOSE. ARIA sends
    /// only ENABLE 0 and CLOSE.
    pub stop_on_close: bool,
    /// Capacity of the command channel.
    pub command_queue: usize,
    /// Capacity of the event channel (events beyond it are dropped and counted).
    pub event_queue: usize,
}

impl Default for ClientConfig {
    fn default() -> Self {
        Self {
            handshake: HandshakeConfig::default(),
            link_timeout: aria::CONNECTION_TIMEOUT,
            write_timeout: Duration::from_secs(2),
            reflector: ReflectorConfig::default(),
            sonar: SonarConfig::default(),
            laser: false,
            true_pose: false,
            sim_info: true,
            encoders: false,
            reconnect: None,
            stop_on_close: true,
            command_queue: 32,
            event_queue: 64,
        }
    }
}
