//! Ingest in Rerun: the raw skeleton (joints and bones) over time, the selected joint, tracking
//! gaps, the segmentation's start and end points, and every demonstration's path, moving position,
//! velocity arrow and speed. Entity paths and timelines come from `viewer_blueprints::entities`,
//! which the ingest layout points its views at.
//!
//! Times are seconds since the recording's first sample (the report's origin), so the skeleton,
//! the demonstrations and the report's `start_s`/`end_s` line up on one `sample_time` timeline.

use super::pipeline::{Outcome, Report};
use super::{Recording, Track};
use re_sdk::{log::TimeColumn, RecordingStream, RecordingStreamResult};
use re_sdk_types::archetypes::{LineStrips3D, Points3D, TextDocument};
use re_sdk_types::components::Radius;
use std::collections::BTreeMap;
use viewer_blueprints::entities::{self, timelines};
use viewer_blueprints::logging::{f32v, log_world_frame, seconds_since};
pub use viewer_blueprints::logging::{log_demonstrations, ARROW_TIME_S};

/// Logs everything about one ingest run: what the recording holds and what the pipeline made of it.
pub fn log_ingest(
    rec: &RecordingStream,
    recording: &Recording,
    outcome: &Outcome,
) -> RecordingStreamResult<()> {
    let report = &outcome.report;
    log_world_frame(rec)?;
    log_skeleton(rec, recording, report)?;
    log_selected_joint(rec, recording, report)?;
    log_gaps(rec, recording, report)?;
    log_segment_boundaries(rec, report)?;
    log_demonstrations(rec, &outcome.demos, report.recording_start_ns)?;
    rec.log_static(
        entities::INGEST_SUMMARY,
        &TextDocument::from_markdown(format!("```\n{report}```\n")),
    )
}

/// The chosen person's tracks in the chosen frame (other people and frames would clutter the view).
fn person<'a>(
    recording: &'a Recording,
    report: &'a Report,
) -> impl Iterator<Item = &'a Track> + 'a {
    recording
        .tracks
        .iter()
        .filter(move |t| t.user == report.user && t.frame_id == report.frame_id)
}

/// The chosen person's joints grouped into skeleton frames. Trackers stamp every joint separately
/// (openni_tracker's transforms of one frame differ by a millisecond), so frames are the stamps of
/// the person's longest track and every other joint's sample joins the nearest frame within half
/// the typical frame spacing (a joint without a sample that close is absent from the frame).
fn skeleton_frames<'a>(
    recording: &'a Recording,
    report: &'a Report,
) -> BTreeMap<u64, BTreeMap<&'a str, [f32; 3]>> {
    let tracks: Vec<&Track> = person(recording, report).collect();
    let mut frames: BTreeMap<u64, BTreeMap<&str, [f32; 3]>> = BTreeMap::new();
    let Some(reference) = tracks.iter().max_by_key(|t| t.samples.len()) else {
        return frames;
    };
    let stamps: Vec<u64> = reference.samples.iter().map(|s| s.stamp_ns).collect();
    let mut gaps: Vec<u64> = stamps
        .windows(2)
        .map(|w| w[1].saturating_sub(w[0]))
        .collect();
    gaps.sort_unstable();
    let tolerance = gaps.get(gaps.len() / 2).map_or(u64::MAX, |g| g / 2);
    for track in &tracks {
        for s in &track.samples {
            let Some(p) = s.position else { continue };
            let i = stamps.partition_point(|&t| t < s.stamp_ns);
            let nearest = [i.checked_sub(1), (i < stamps.len()).then_some(i)]
                .into_iter()
                .flatten()
                .min_by_key(|&j| stamps[j].abs_diff(s.stamp_ns));
            if let Some(j) = nearest.filter(|&j| stamps[j].abs_diff(s.stamp_ns) <= tolerance) {
                frames
                    .entry(stamps[j])
                    .or_default()
                    .insert(track.joint.as_str(), f32v(&p));
            }
        }
    }
    frames
}

/// All joints of the chosen person, one batch per stamp, and the bones between joints present at it.
fn log_skeleton(
    rec: &RecordingStream,
    recording: &Recording,
    report: &Report,
) -> RecordingStreamResult<()> {
    let frames = skeleton_frames(recording, report);
    let joints: usize = frames.values().map(|f| f.len()).max().unwrap_or(0);
    // A single tracked joint (LASA, a hand-only export) is not a skeleton; the selected joint shows it.
    if joints < 2 {
        return Ok(());
    }
    let times = TimeColumn::new_duration_secs(
        timelines::SAMPLE_TIME,
        frames
            .keys()
            .map(|&t| seconds_since(report.recording_start_ns, t)),
    );
    let points: Vec<[f32; 3]> = frames.values().flat_map(|f| f.values().copied()).collect();
    let lengths: Vec<usize> = frames.values().map(|f| f.len()).collect();
    rec.send_columns(
        entities::SKELETON_JOINTS,
        [times.clone()],
        Points3D::update_fields()
            .with_positions(points)
            .columns(lengths)?,
    )?;
    rec.log_static(
        entities::SKELETON_JOINTS,
        &Points3D::update_fields().with_radii([Radius::new_ui_points(4.0)]),
    )?;

    let mut strips: Vec<Vec<[f32; 3]>> = Vec::new();
    let mut lengths = Vec::with_capacity(frames.len());
    for frame in frames.values() {
        let before = strips.len();
        for (a, b) in &recording.bones {
            if let (Some(pa), Some(pb)) = (frame.get(a.as_str()), frame.get(b.as_str())) {
                strips.push(vec![*pa, *pb]);
            }
        }
        lengths.push(strips.len() - before);
    }
    if !strips.is_empty() {
        rec.send_columns(
            entities::SKELETON_BONES,
            [times],
            LineStrips3D::update_fields()
                .with_strips(strips)
                .columns(lengths)?,
        )?;
    }
    Ok(())
}

fn log_selected_joint(
    rec: &RecordingStream,
    recording: &Recording,
    report: &Report,
) -> RecordingStreamResult<()> {
    let samples: Vec<(f64, [f32; 3])> = recording
        .tracks_of(&report.joint, report.user.as_deref())
        .filter(|t| t.frame_id == report.frame_id)
        .flat_map(|t| t.samples.iter())
        .filter_map(|s| {
            s.position.map(|p| {
                (
                    seconds_since(report.recording_start_ns, s.stamp_ns),
                    f32v(&p),
                )
            })
        })
        .collect();
    if samples.is_empty() {
        return Ok(());
    }
    let times = TimeColumn::new_duration_secs(timelines::SAMPLE_TIME, samples.iter().map(|s| s.0));
    rec.send_columns(
        entities::SELECTED_JOINT,
        [times],
        Points3D::update_fields()
            .with_positions(samples.iter().map(|s| s.1))
            .columns_of_unit_batches()?,
    )?;
    rec.log_static(
        entities::SELECTED_JOINT,
        &Points3D::update_fields()
            .with_radii([Radius::new_ui_points(7.0)])
            .with_colors([re_sdk_types::components::Color::from_rgb(230, 30, 30)])
            .with_labels([report.joint.as_str()]),
    )
}

/// The last tracked position at or before `t_s` and the first at or after it, in the gap's episode.
fn tracked_around(
    recording: &Recording,
    report: &Report,
    episode: usize,
    t_s: f64,
    after: bool,
) -> Option<[f32; 3]> {
    let mut best: Option<(f64, [f32; 3])> = None;
    for track in recording
        .tracks_of(&report.joint, report.user.as_deref())
        .filter(|t| t.episode == episode)
    {
        for s in &track.samples {
            let (Some(p), t) = (
                s.position,
                seconds_since(report.recording_start_ns, s.stamp_ns),
            ) else {
                continue;
            };
            let d = if after { t - t_s } else { t_s - t };
            if d >= -1e-9 && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, f32v(&p)));
            }
        }
    }
    best.map(|b| b.1)
}

/// Each tracking gap as a line from the last position before it to the first after it.
fn log_gaps(
    rec: &RecordingStream,
    recording: &Recording,
    report: &Report,
) -> RecordingStreamResult<()> {
    let mut strips = Vec::new();
    let mut labels = Vec::new();
    for g in &report.gaps {
        let before = tracked_around(recording, report, g.episode, g.start_s, false);
        let after = tracked_around(recording, report, g.episode, g.end_s, true);
        if let (Some(a), Some(b)) = (before, after) {
            strips.push(vec![a, b]);
            labels.push(format!(
                "gap {:.2}-{:.2} s: {}",
                g.start_s, g.end_s, g.cause
            ));
        }
    }
    if strips.is_empty() {
        return Ok(());
    }
    rec.log_static(
        entities::GAPS,
        &LineStrips3D::new(strips)
            .with_colors([re_sdk_types::components::Color::from_rgb(255, 0, 255)])
            .with_radii([Radius::new_ui_points(2.0)])
            .with_labels(labels),
    )
}

/// Where each demonstration starts and ends.
fn log_segment_boundaries(rec: &RecordingStream, report: &Report) -> RecordingStreamResult<()> {
    if report.demos.is_empty() {
        return Ok(());
    }
    let mut points = Vec::new();
    let mut labels = Vec::new();
    let mut colors = Vec::new();
    for d in &report.demos {
        for (p, what, c) in [
            (&d.start, "start", (40, 180, 40)),
            (&d.end, "end", (200, 40, 40)),
        ] {
            // The viewer shows Cartesian recordings (a report of positions stores 3 numbers).
            let xyz: [f64; 3] = std::array::from_fn(|i| p.get(i).copied().unwrap_or(0.0));
            points.push(viewer_blueprints::logging::f32x3(&xyz));
            labels.push(format!(
                "demo {} {what} ({:.2} s)",
                d.index,
                if what == "start" { d.start_s } else { d.end_s }
            ));
            colors.push(re_sdk_types::components::Color::from_rgb(c.0, c.1, c.2));
        }
    }
    rec.log_static(
        entities::SEGMENT_BOUNDARIES,
        &Points3D::new(points)
            .with_labels(labels)
            .with_colors(colors)
            .with_radii([Radius::new_ui_points(6.0)]),
    )
}
