//! Serial ports: 8 data bits, no parity, one stop bit, no flow control (protocol.md §2.1),
//! opened exclusively so two clients cannot fight over one robot.

use std::io;
use std::path::Path;

use tokio_serial::{DataBits, FlowControl, Parity, SerialPortBuilderExt, StopBits};

/// Opens a serial port at `baud`, 8N1, no flow control.
pub fn open_serial(path: &Path, baud: u32) -> io::Result<tokio_serial::SerialStream> {
    let name = path.to_string_lossy();
    tokio_serial::new(name, baud)
        .data_bits(DataBits::Eight)
        .parity(Parity::None)
        .stop_bits(StopBits::One)
        .flow_control(FlowControl::None)
        .open_native_async()
        .map_err(io::Error::from)
}
