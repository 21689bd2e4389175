//! ROS 2 bags in MCAP through `mcap`'s sans-IO linear reader: the file is read in pieces of
//! at most 1 MiB, chunks (zstd, lz4 or none) are decompressed one at a time, so memory
//! stays bounded by the largest record (capped at 256 MiB) whatever the bag's size.

use std::collections::HashMap;
use std::io::Read as _;
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::{BagError, Collector, Payload, TopicKind};
use crate::ros2::msgs;

const READ_PIECE: usize = 1 << 20;
const RECORD_LIMIT: usize = 256 << 20;

/// Reads every message of the bag into `c`.
pub(super) fn read(path: &Path, c: &mut Collector<'_>) -> Result<(), BagError> {
    let io = |source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default().with_record_length_limit(RECORD_LIMIT),
    );
    let mut schemas: HashMap<u16, String> = HashMap::new();
    let mut channels: HashMap<u16, Option<TopicKind>> = HashMap::new();
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let buf = reader.insert(n.clamp(1, READ_PIECE));
                let got = file.read(buf).map_err(io)?;
                reader.notify_read(got);
            }
            Ok(LinearReadEvent::Record { data, opcode }) => {
                let rec = mcap::parse_record(opcode, data)
                    .map_err(|e| c.malformed(format!("bad MCAP record: {e}")))?;
                match rec {
                    Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    Record::Channel(ch) => {
                        let ty = schemas.get(&ch.schema_id).map_or("", String::as_str);
                        let kind = c.on_topic(&ch.topic, ty)?;
                        if kind.is_some() && ch.message_encoding != "cdr" {
                            return Err(c.malformed(format!(
                                "topic {} is encoded as {:?}; p3d reads ROS 2 CDR",
                                ch.topic, ch.message_encoding
                            )));
                        }
                        channels.insert(ch.id, kind);
                    }
                    Record::Message { header, data } => match channels.get(&header.channel_id) {
                        Some(Some(kind)) => c.on_message(header.log_time, decode(*kind, &data)),
                        Some(None) => c.other(),
                        None => {
                            return Err(c.malformed(format!(
                                "a message on channel {} comes before that channel is described",
                                header.channel_id
                            )))
                        }
                    },
                    _ => {}
                }
            }
            Err(mcap::McapError::UnexpectedEof) => {
                return Err(c.malformed("the file ends in the middle of the bag (truncated)"))
            }
            Err(e) => return Err(c.malformed(format!("not a readable MCAP file: {e}"))),
        }
    }
    Ok(())
}

fn decode(kind: TopicKind, b: &[u8]) -> Option<Payload> {
    match kind {
        TopicKind::Pose => msgs::Odometry::decode(b).ok().map(|o| Payload::Pose {
            x_m: o.pose.position.x,
            y_m: o.pose.position.y,
            yaw: o.pose.orientation.yaw(),
        }),
        TopicKind::Sonar => msgs::PointCloud::decode(b)
            .ok()
            .map(|p| Payload::Sonar(p.points)),
        TopicKind::Bumpers => msgs::BumperState::decode(b).ok().map(|s| Payload::Bumpers {
            front: s.front_bumpers,
            rear: s.rear_bumpers,
        }),
    }
}
