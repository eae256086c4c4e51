//! Cutting the smoothed pieces of tracking into demonstrations to be, by the recording's [`Segmentation`]:
//! the user's windows, one per episode, or rest to rest. The rules themselves live in [`super::segment`];
//! this module applies them to the pieces and turns what does not fit into errors or dropped segments.

use super::report::{DropReason, DroppedSegment, Segmentation};
use super::tracking::Piece;
use super::{derivative, savgol, segment, PipelineError, Settings, Smoothing, Stored, Window};
use nalgebra::SVector;
use std::ops::Range;

/// A piece of tracking with its sample times (seconds since the recording start) and smoothed positions.
pub(super) struct Smoothed<const D: usize> {
    pub piece: Piece<D>,
    pub times_s: Vec<f64>,
    pub positions: Vec<SVector<f64, D>>,
}

impl<const D: usize> Smoothed<D> {
    pub fn dropped(
        &self,
        range: Range<usize>,
        reason: DropReason,
        stored: Stored,
    ) -> DroppedSegment {
        DroppedSegment {
            episode: self.piece.episode,
            start_s: self.times_s[range.start],
            end_s: self.times_s[range.end - 1],
            samples: range.len(),
            end: stored.coords(&self.positions[range.end - 1]),
            reason,
        }
    }
}

/// A demonstration to be: a sample range of a smoothed piece.
pub(super) struct Cut {
    pub piece: usize,
    pub range: Range<usize>,
}

/// The fewest samples a demonstration may have, and the smoothing that needs them (for messages).
pub(super) struct MinSamples {
    pub needed: usize,
    window: String,
}

impl MinSamples {
    pub fn of(smoothing: &Smoothing) -> Self {
        Self {
            needed: smoothing.min_samples(),
            window: smoothing.to_string(),
        }
    }

    pub fn too_short(&self, what: String, samples: usize) -> PipelineError {
        PipelineError::TooShort {
            what,
            samples,
            needed: self.needed,
            window: self.window.clone(),
        }
    }
}

/// `first-last` of non-empty sample times, for messages.
pub(super) fn interval(times: &[f64]) -> String {
    format!("{:.3}-{:.3}", times[0], times[times.len() - 1])
}

/// Smooths every piece long enough for the smoothing window; shorter ones (kept only when nothing else
/// was tracked) stay as they are.
pub(super) fn smooth<const D: usize>(
    pieces: Vec<Piece<D>>,
    smoothing: &Smoothing,
    min_samples: usize,
    origin_ns: u64,
) -> Vec<Smoothed<D>> {
    pieces
        .into_iter()
        .map(|piece| {
            let times_s = piece.times_s(origin_ns);
            let positions = match smoothing {
                Smoothing::SavitzkyGolay(sg) if piece.samples() >= min_samples => {
                    savgol::smooth(sg, &times_s, &piece.positions)
                }
                _ => piece.positions.clone(),
            };
            Smoothed {
                piece,
                times_s,
                positions,
            }
        })
        .collect()
}

/// The cuts of `smoothed` by `segmentation`; motions too short or not moving go to `dropped`.
pub(super) fn cut<const D: usize>(
    smoothed: &[Smoothed<D>],
    segmentation: Segmentation,
    settings: &Settings,
    minimum: &MinSamples,
    stored: Stored,
    dropped: &mut Vec<DroppedSegment>,
) -> Result<Vec<Cut>, PipelineError> {
    Ok(match segmentation {
        Segmentation::Windows => by_windows(smoothed, &settings.windows, minimum)?,
        Segmentation::OnePerEpisode => smoothed
            .iter()
            .enumerate()
            .map(|(piece, s)| Cut {
                piece,
                range: 0..s.piece.samples(),
            })
            .collect(),
        Segmentation::RestToRest => {
            rest_to_rest(smoothed, settings, minimum.needed, stored, dropped)
        }
    })
}

/// One cut per window; a window must fall inside one piece and hold enough samples.
fn by_windows<const D: usize>(
    smoothed: &[Smoothed<D>],
    windows: &[Window],
    minimum: &MinSamples,
) -> Result<Vec<Cut>, PipelineError> {
    let tracked: Vec<String> = smoothed.iter().map(|s| interval(&s.times_s)).collect();
    let mut cuts = Vec::new();
    for w in windows {
        let hits: Vec<(usize, Range<usize>)> = smoothed
            .iter()
            .enumerate()
            .map(|(i, s)| (i, w.range(&s.times_s)))
            .filter(|(_, r)| !r.is_empty())
            .collect();
        match hits.as_slice() {
            [] => {
                return Err(PipelineError::EmptyWindow {
                    window: w.to_string(),
                    tracked,
                })
            }
            [(piece, range)] => {
                if range.len() < minimum.needed {
                    return Err(minimum.too_short(format!("segment window {w}"), range.len()));
                }
                cuts.push(Cut {
                    piece: *piece,
                    range: range.clone(),
                });
            }
            [(a, _), (b, _), ..] => {
                let gap = format!(
                    "{:.3}-{:.3} s",
                    smoothed[*a].times_s.last().copied().unwrap_or(0.0),
                    smoothed[*b].times_s[0]
                );
                return Err(PipelineError::WindowCrossesGap {
                    window: w.to_string(),
                    gap,
                    tracked,
                });
            }
        }
    }
    Ok(cuts)
}

/// The motions from rest to rest of every piece, by the speed of its smoothed positions.
fn rest_to_rest<const D: usize>(
    smoothed: &[Smoothed<D>],
    settings: &Settings,
    min_samples: usize,
    stored: Stored,
    dropped: &mut Vec<DroppedSegment>,
) -> Vec<Cut> {
    let mut cuts = Vec::new();
    for (piece, s) in smoothed.iter().enumerate() {
        let v = derivative::central_differences(&s.times_s, &s.positions);
        for m in segment::rest_to_rest(&s.times_s, &v, &settings.rest) {
            let reason = m.dropped.or_else(|| {
                (m.range.len() < min_samples).then_some(DropReason::Fragment {
                    needed: min_samples,
                })
            });
            match reason {
                Some(reason) => dropped.push(s.dropped(m.range, reason, stored)),
                None => cuts.push(Cut {
                    piece,
                    range: m.range,
                }),
            }
        }
    }
    cuts
}
