//! Feeding a live client's decoded stream ([`crate::client::stream`]) to a
//! [`super::MapBuilder`]: the packets the link task decoded once, with the times a
//! recording of the session holds, so the live map equals `p3d map RECORDING`'s.

use crate::client::Subscription;

/// Feeds every item of `sub` into `builder` until the connection has ended for good, then
/// returns the builder.
pub async fn feed_until_closed(
    mut sub: Subscription,
    mut builder: super::MapBuilder,
) -> super::MapBuilder {
    while let Some(item) = sub.recv().await {
        builder.on_timed(&item);
    }
    if sub.dropped() > 0 {
        tracing::warn!(
            dropped = sub.dropped(),
            "the live map missed packets (the mapper fell behind the robot)"
        );
    }
    builder
}
