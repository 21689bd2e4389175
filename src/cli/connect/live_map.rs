//! `p3d connect --map-out` / `--view`: the live mapper, a subscriber of the link's decoded
//! stream that writes snapshots and shows the map, and the end of the session for it.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use crate::client::Robot;
use crate::view::live::Notes;

use super::super::CliError;

/// Maps from the link's decoded stream while the session runs, writing snapshots; the last
/// one when the session ends (the stream ends with the connection).
pub(super) async fn live_map(
    mut rx: crate::client::Subscription,
    mut builders: Vec<crate::map_pipeline::MapBuilder>,
    dir: Option<PathBuf>,
    every: Duration,
    view: Option<(Arc<crate::view::ViewHub>, Arc<Notes>)>,
    ros_map: Option<super::super::ros2::MapFeed>,
) -> Result<(), CliError> {
    // A snapshot skips a map with nothing in it yet; the last write says why a map could
    // not be made at all.
    let write =
        |builders: &mut [crate::map_pipeline::MapBuilder], last: bool| -> Result<(), CliError> {
            // Without --map-out the map is only shown.
            let Some(dir) = &dir else {
                return Ok(());
            };
            let several = builders.len() > 1;
            let mut problems = Vec::new();
            for b in builders.iter_mut() {
                let usable = if last { b.finish() } else { b.check() };
                if let Err(e) = usable {
                    if last {
                        problems.push(format!("{}: no map written: {e}", b.method()));
                    }
                    continue;
                }
                let d = if several {
                    dir.join(b.method().to_string())
                } else {
                    dir.clone()
                };
                crate::map_pipeline::output::write_outputs(&d, b).map_err(CliError::from)?;
            }
            if problems.is_empty() {
                Ok(())
            } else {
                Err(CliError::Other(problems.join("; ")))
            }
        };
    let mut tick = tokio::time::interval(every);
    tick.tick().await;
    let mut shown = tokio::time::interval(VIEW_MAP_EVERY);
    shown.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut ros_tick = tokio::time::interval(every);
    loop {
        tokio::select! {
            r = rx.recv() => match r {
                Some(item) => {
                    for b in &mut builders {
                        b.on_timed(&item);
                    }
                }
                None => break,
            },
            _ = tick.tick(), if dir.is_some() => write(&mut builders, false)?,
            _ = shown.tick(), if view.is_some() => show_map(&builders, view.as_ref()),
            _ = ros_tick.tick(), if ros_map.is_some() => super::super::ros2::feed_map(&builders, ros_map.as_ref()),
        }
    }
    show_map(&builders, view.as_ref());
    super::super::ros2::feed_map(&builders, ros_map.as_ref());
    if rx.dropped() > 0 {
        note!(
            "p3d: the live map missed {} of the robot's packets (the mapper fell behind); \
             `p3d map` on the recording gives the complete map",
            rx.dropped()
        );
    }
    write(&mut builders, true)
}

/// How often the view is sent the map's changed cells.
const VIEW_MAP_EVERY: Duration = Duration::from_secs(1);

/// Sends the first method's map to the view (its changed cells only), and tells the view
/// how the mapper reads the sonar.
fn show_map(
    builders: &[crate::map_pipeline::MapBuilder],
    view: Option<&(Arc<crate::view::ViewHub>, Arc<Notes>)>,
) {
    let (Some((hub, notes)), Some(b)) = (view, builders.first()) else {
        return;
    };
    notes.set_ray(b.stats().sonar_model == Some(crate::mapping::SonarModelKind::Ray));
    hub.map(b.map(), [0.0, 0.0, 0.0]);
}

/// After the session: the map's last snapshot is written once the link is closed.
pub(super) async fn finish_map(
    ended: Result<Option<CliError>, CliError>,
    robot: &mut Robot,
    mapper: Option<tokio::task::JoinHandle<Result<(), CliError>>>,
    to_files: bool,
) -> Result<Option<CliError>, CliError> {
    let Some(task) = mapper else { return ended };
    // Closing the link ends the decoded stream, and with it the mapper.
    let closed = robot.disconnect_in_place().await;
    let mapped = task.await.map_err(|e| CliError::Task {
        what: "the mapper",
        source: e,
    })?;
    if let Err(e) = &mapped {
        note!("p3d: {e}");
    } else if to_files {
        note!("p3d: map written");
    }
    match (ended, closed) {
        (Err(e), _) => Err(e),
        (Ok(Some(e)), _) => Ok(Some(e)),
        (Ok(None), Err(e)) => Ok(Some(CliError::from(e))),
        (Ok(None), Ok(())) => mapped.map(|_| None),
    }
}
