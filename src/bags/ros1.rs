//! ROS 1 bags (format 2.0) through the `rosbag` crate: the file is memory-mapped, chunks
//! are decompressed (none, bz2, lz4) one at a time as they are iterated, so a bag larger
//! than memory is read in pieces the kernel pages in and out.

use std::collections::HashMap;
use std::path::Path;

use rosbag::{ChunkRecord, IndexRecord, MessageRecord, RosBag};

use super::{ros1_msgs, BagError, Collector, TopicKind, ROS1_MAGIC};

/// Reads every message of the bag into `c`.
pub(super) fn read(path: &Path, c: &mut Collector<'_>) -> Result<(), BagError> {
    check_header(path, c)?;
    let bag =
        RosBag::new(path).map_err(|e| c.malformed(format!("not a readable ROS 1 bag: {e}")))?;
    // `rosbag` indexes its map with offsets from the file; the checks above keep them in
    // bounds, and this keeps any case they miss an error instead of a crash.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read_bag(&bag, c)));
    match result {
        Ok(r) => r,
        Err(_) => Err(c.malformed("the bag's records point outside the file")),
    }
}

fn read_bag(bag: &RosBag, c: &mut Collector<'_>) -> Result<(), BagError> {
    // conn id -> kind (None = a topic p3d does not read).
    let mut conns: HashMap<u32, Option<TopicKind>> = HashMap::new();
    // The index repeats the chunks' connection records; a damaged index (a cut file) is
    // not fatal since the chunks describe their connections too. `rosbag`'s iterator
    // does not advance past a bad record, so stop at the first.
    for rec in bag.index_records() {
        match rec {
            Ok(IndexRecord::Connection(conn)) => {
                conns.insert(conn.id, c.on_topic(conn.topic, conn.tp)?);
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    for rec in bag.chunk_records() {
        let chunk = match rec {
            Ok(ChunkRecord::Chunk(chunk)) => chunk,
            Ok(ChunkRecord::IndexData(_)) => continue,
            Err(e) => return Err(c.malformed(format!("bad chunk: {e}"))),
        };
        for m in chunk.messages() {
            match m {
                Ok(MessageRecord::Connection(conn)) => {
                    if let std::collections::hash_map::Entry::Vacant(e) = conns.entry(conn.id) {
                        e.insert(c.on_topic(conn.topic, conn.tp)?);
                    }
                }
                Ok(MessageRecord::MessageData(msg)) => match conns.get(&msg.conn_id) {
                    Some(Some(kind)) => {
                        let payload = match kind {
                            TopicKind::Pose => ros1_msgs::odometry(msg.data),
                            TopicKind::Sonar => ros1_msgs::point_cloud(msg.data),
                            TopicKind::Bumpers => ros1_msgs::bumper_state(msg.data),
                        };
                        c.on_message(msg.time, payload);
                    }
                    Some(None) => c.other(),
                    None => {
                        return Err(c.malformed(format!(
                            "a message of connection {} comes before that connection is described",
                            msg.conn_id
                        )))
                    }
                },
                Err(e) => return Err(c.malformed(format!("bad record in a chunk: {e}"))),
            }
        }
    }
    Ok(())
}

/// Checks the bag header's `index_pos` against the file's length before `rosbag` slices
/// the map with it: a truncated or never-closed bag is said as such.
fn check_header(path: &Path, c: &Collector<'_>) -> Result<(), BagError> {
    use std::io::Read as _;
    let io = |source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    let mut head = Vec::with_capacity(4096);
    file.take(4096).read_to_end(&mut head).map_err(io)?;
    let rest = head.get(ROS1_MAGIC.len()..).unwrap_or_default();
    let truncated = || c.malformed("the file ends inside the bag header (truncated)");
    let u32_at = |b: &[u8], at: usize| -> Option<usize> {
        let v = b.get(at..at + 4)?.try_into().ok().map(u32::from_le_bytes)?;
        usize::try_from(v).ok()
    };
    let header_len = u32_at(rest, 0).ok_or_else(truncated)?;
    let header = rest.get(4..4 + header_len).ok_or_else(truncated)?;
    let data_len = u32_at(rest, 4 + header_len).ok_or_else(truncated)?;
    let start = (ROS1_MAGIC.len() + 8 + header_len + data_len) as u64;
    let mut index_pos = None;
    let mut at = 0;
    while let Some(n) = u32_at(header, at) {
        let field = header.get(at + 4..at + 4 + n).ok_or_else(truncated)?;
        if let Some(v) = field.strip_prefix(b"index_pos=") {
            index_pos = v.try_into().ok().map(u64::from_le_bytes);
        }
        at += 4 + n;
    }
    let index_pos = index_pos.ok_or_else(|| c.malformed("the bag header has no index_pos"))?;
    if index_pos == 0 {
        return Err(c.malformed(
            "the bag has no index (its recording was not closed); `rosbag reindex` repairs it",
        ));
    }
    if index_pos < start || index_pos > len {
        return Err(c.malformed(format!(
            "the bag's index is at byte {index_pos} but the file has {len} bytes (truncated; \
             `rosbag reindex` may recover what is there)"
        )));
    }
    Ok(())
}
