//! The per-cycle trace (`--trace FILE`): one JSON object per line per cycle, flushed as it
//! is written so that a crash or Ctrl-C leaves every cycle up to it on disk.
//!
//! ```json
//! {"t":12.3,"sip":123,"pose":[1510.2,-1598.7,0.4],
//!  "fired":[{"name":"parallel","priority":85,"phase":"band","asked":{"vel":[200.0,1.0],"delta_heading":[-1.0,1.0]}},
//!           {"name":"find_wall","priority":70,"phase":"cruise","asked":{"vel":[200.0,1.0],"delta_heading":[0.0,1.0]}}],
//!  "resolved":[{"channel":"vel","value":200.0,"strength":1.0,"by":["parallel"]}, …],
//!  "orders":[{"head":{"global_deg":-0.6,"raw_deg":-1}}]}
//! ```
//!
//! `fired` lists what each behaviour asked; `resolved` what the arbiter made of it and which
//! behaviours' wishes got in (largest share first): a behaviour that fired but is missing
//! from every `by` was masked by higher priorities. `orders` are the commands that changed.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use super::Cycle;

/// Writes cycles as JSON lines.
pub struct TraceWriter {
    out: Box<dyn Write + Send>,
}

impl std::fmt::Debug for TraceWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("TraceWriter")
    }
}

impl TraceWriter {
    /// A trace file (created or truncated).
    pub fn create(path: &Path) -> io::Result<Self> {
        Ok(Self::new(BufWriter::new(File::create(path)?)))
    }

    /// A trace to any writer.
    pub fn new(out: impl Write + Send + 'static) -> Self {
        Self { out: Box::new(out) }
    }

    /// Writes one cycle and flushes.
    pub fn write(&mut self, c: &Cycle) -> io::Result<()> {
        serde_json::to_writer(&mut self.out, c).map_err(io::Error::other)?;
        self.out.write_all(b"\n")?;
        self.out.flush()
    }

    /// Flushes.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{Controller, Params, Scripted};
    use std::sync::{Arc, Mutex};

    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);

    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn one_parsable_line_per_cycle() {
        let buf = Shared::default();
        let mut w = TraceWriter::new(buf.clone());
        let mut c = Controller::from_params(&Params::fixed());
        for i in 0..3 {
            let p = Scripted::at(0.0, 0.0, 0.0, f64::from(i) * 0.1).build();
            w.write(&c.cycle(&p)).unwrap();
        }
        let text = String::from_utf8(buf.0.lock().unwrap().clone()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        for l in lines {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            assert!(v["fired"].is_array() && v["resolved"].is_array() && v["orders"].is_array());
        }
    }
}
