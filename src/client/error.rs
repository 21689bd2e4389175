//! Errors of the client: connecting, and commands on a running connection. "The link is
//! down" is kept apart from "the robot would not do the handshake".

use std::io;

use super::handshake::HandshakeError;

/// Why `Robot::connect` failed.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    /// The port or socket could not be opened.
    #[error("cannot open {target}: {source}")]
    Open {
        /// What was opened.
        target: String,
        /// Why.
        source: io::Error,
    },
    /// The link opened but the robot did not complete the handshake.
    #[error("{target}: {source}")]
    Handshake {
        /// What was connected to.
        target: String,
        /// What was tried.
        source: HandshakeError,
    },
    /// The peer closed the connection during the handshake.
    #[error("{target} closed the connection during the handshake (is another client connected?)")]
    Closed {
        /// What was connected to.
        target: String,
    },
    /// Reading or writing failed during the handshake.
    #[error("{target}: link failed during the handshake: {source}")]
    Io {
        /// What was connected to.
        target: String,
        /// Why.
        source: io::Error,
    },
    /// The connection task ended before reporting (a bug or a runtime shutdown).
    #[error("the connection task ended before the handshake finished")]
    Task,
}

/// Why a command or the connection failed after connecting.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ClientError {
    /// The link is down (and being re-established, with `--reconnect`).
    #[error("the link to the robot is down")]
    NotConnected,
    /// The connection has ended; the handle is no longer useful.
    #[error("the connection to the robot has ended")]
    Closed,
    /// The link was lost and not re-established.
    #[error("lost the link to the robot: {0}")]
    LinkLost(String),
    /// Reconnecting failed.
    #[error("could not reconnect to the robot: {0}")]
    Reconnect(String),
}
