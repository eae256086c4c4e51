//! Records for the unit tests: a plausible `cdsp.ingest` record of one recording.

use crate::ingest_record::report::{
    DemoSummary, Report, SampleCounts, Segmentation, Spread, UserChoice,
};
use crate::ingest_record::{IngestRecord, IngestSettings, IngestSummary, Settings};
use crate::source::{Format, SourceRef};

/// The report of a recording that gave `demos` demonstrations.
pub fn report(demos: usize) -> Report {
    Report {
        joint: "right_hand".into(),
        user: Some("1".into()),
        user_choice: UserChoice::OnlyUser,
        frame_id: "openni_depth_frame".into(),
        dim: 3,
        recording_start_ns: 1_000_000_000,
        segmentation: Segmentation::RestToRest,
        samples: SampleCounts {
            total: 100,
            untracked: 3,
            duplicates: 0,
            outliers: 1,
        },
        demos: (0..demos)
            .map(|index| DemoSummary {
                index,
                episode: 0,
                start_s: index as f64,
                end_s: index as f64 + 0.5,
                duration_s: 0.5,
                samples: 5,
                start: vec![0.1, 0.2, 0.3],
                end: vec![1.0, -0.2, 0.9],
                distance_to_goal: 0.01,
            })
            .collect(),
        dropped: Vec::new(),
        gaps: Vec::new(),
        goal: vec![1.0, -0.2, 0.9],
        spread: Spread {
            count: demos,
            max: 0.01,
            rms: 0.01,
        },
    }
}

/// The record of `demos` demonstrations of `path` (a ROS 1 bag) by `user`.
pub fn record(path: &str, user: Option<&str>, demos: usize) -> IngestRecord {
    IngestRecord {
        tool_version: "0.1.0".into(),
        sources: vec![SourceRef {
            path: path.into(),
            sha256: "ab".repeat(32),
            format: Format::Ros1Bag,
        }],
        joint: "right_hand".into(),
        user: user.map(Into::into),
        frame_id: "openni_depth_frame".into(),
        dim: 3,
        space: crate::StateSpace::Cartesian,
        settings: IngestSettings {
            pipeline: Settings::defaults_for(3),
            topic: None,
            skeleton: false,
        },
        summary: IngestSummary::Recording(Box::new(report(demos))),
    }
}
