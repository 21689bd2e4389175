//! What `p3d connect TARGET` means: a serial port path or a TCP `host[:port]`.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

/// MobileSim's (and ARIA's) default TCP port.
pub const DEFAULT_PORT: u16 = 8101;
/// ARIA's default serial rate.
pub const DEFAULT_BAUD: u32 = 9600;

/// Where the robot is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// A serial port (8N1, no flow control).
    Serial {
        /// Device or link path.
        path: PathBuf,
    },
    /// A TCP endpoint (MobileSim, a serial-to-Ethernet bridge).
    Tcp {
        /// Host name or address.
        host: String,
        /// Port.
        port: u16,
    },
}

/// A target that cannot be understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TargetError {
    /// Empty string.
    #[error("no target given: use a serial port path (/dev/ttyUSB0) or host[:port]")]
    Empty,
    /// The port part is not a number.
    #[error("bad TCP port {port:?} in {target:?}: expected a number from 1 to 65535")]
    BadPort {
        /// The whole target.
        target: String,
        /// The port part.
        port: String,
    },
}

impl FromStr for Target {
    type Err = TargetError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        if s.is_empty() {
            return Err(TargetError::Empty);
        }
        if looks_like_path(s) {
            return Ok(Self::Serial { path: s.into() });
        }
        let bad = |port: &str| TargetError::BadPort {
            target: s.to_string(),
            port: port.to_string(),
        };
        let parse_port = |p: &str| match p.parse::<u16>() {
            Ok(0) | Err(_) => Err(bad(p)),
            Ok(n) => Ok(n),
        };
        // [v6]:port or [v6]
        if let Some(rest) = s.strip_prefix('[') {
            if let Some((host, tail)) = rest.split_once(']') {
                let port = match tail.strip_prefix(':') {
                    Some(p) => parse_port(p)?,
                    None if tail.is_empty() => DEFAULT_PORT,
                    None => return Err(bad(tail)),
                };
                return Ok(Self::Tcp {
                    host: host.to_string(),
                    port,
                });
            }
        }
        match s.matches(':').count() {
            0 => Ok(Self::Tcp {
                host: s.to_string(),
                port: DEFAULT_PORT,
            }),
            1 => {
                let (host, port) = s.split_once(':').unwrap_or((s, ""));
                Ok(Self::Tcp {
                    host: if host.is_empty() { "localhost" } else { host }.to_string(),
                    port: parse_port(port)?,
                })
            }
            // A bare IPv6 address.
            _ => Ok(Self::Tcp {
                host: s.to_string(),
                port: DEFAULT_PORT,
            }),
        }
    }
}

fn looks_like_path(s: &str) -> bool {
    s.starts_with('/')
        || s.starts_with("./")
        || s.starts_with("../")
        || s.starts_with('~')
        || s.contains(std::path::MAIN_SEPARATOR)
        || (cfg!(windows) && s.to_ascii_uppercase().starts_with("COM"))
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Serial { path } => write!(f, "{}", path.display()),
            Self::Tcp { host, port } if host.contains(':') => write!(f, "[{host}]:{port}"),
            Self::Tcp { host, port } => write!(f, "{host}:{port}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(s: &str) -> Result<Target, TargetError> {
        s.parse()
    }

    #[test]
    fn paths_are_serial() {
        for p in [
            "/dev/ttyS0",
            "/dev/ttyUSB0",
            "./pty",
            "../x/ttyV0",
            "/tmp/p3d-pty",
        ] {
            assert_eq!(t(p), Ok(Target::Serial { path: p.into() }), "{p}");
        }
    }

    #[test]
    fn hosts_are_tcp_with_default_port() {
        let tcp = |h: &str, p| Target::Tcp {
            host: h.into(),
            port: p,
        };
        assert_eq!(t("localhost:8101"), Ok(tcp("localhost", 8101)));
        assert_eq!(t("localhost"), Ok(tcp("localhost", 8101)));
        assert_eq!(t("10.0.0.5:8102"), Ok(tcp("10.0.0.5", 8102)));
        assert_eq!(t(":8105"), Ok(tcp("localhost", 8105)));
        assert_eq!(t("[::1]:9000"), Ok(tcp("::1", 9000)));
        assert_eq!(t("[::1]"), Ok(tcp("::1", 8101)));
        assert_eq!(t("::1"), Ok(tcp("::1", 8101)));
        assert_eq!(tcp("::1", 9000).to_string(), "[::1]:9000");
        assert_eq!(tcp("robot", 8101).to_string(), "robot:8101");
    }

    #[test]
    fn bad_ports_are_errors() {
        assert!(matches!(t("host:abc"), Err(TargetError::BadPort { .. })));
        assert!(matches!(t("host:0"), Err(TargetError::BadPort { .. })));
        assert!(matches!(t("host:70000"), Err(TargetError::BadPort { .. })));
        assert_eq!(t("  "), Err(TargetError::Empty));
        let e = t("host:x").unwrap_err().to_string();
        assert!(e.contains("expected a number"), "{e}");
    }
}
