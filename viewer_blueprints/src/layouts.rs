//! The viewer layouts (Rerun blueprints) of cdsp's recordings, built with Rerun's blueprint API.
//! The tools embed them in what they log; `write-blueprints` saves them as `.rbl` files.

use crate::entities::{self, timelines};
use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial3DView, TextDocumentView,
    TextLogView, TimePanel, TimeSeriesView, Vertical,
};

/// One layout per stage, plus the robot view of a replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Layout {
    Ingest,
    Learn,
    Replay,
    Baxter,
}

impl Layout {
    pub const ALL: [Layout; 4] = [
        Layout::Ingest,
        Layout::Learn,
        Layout::Replay,
        Layout::Baxter,
    ];

    /// Short name, also the `.rbl` file stem.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Ingest => "ingest",
            Layout::Learn => "learn",
            Layout::Replay => "replay",
            Layout::Baxter => "baxter",
        }
    }

    pub fn file_name(self) -> String {
        format!("{}.rbl", self.name())
    }

    /// The Rerun application id of recordings shown with this layout. The viewer keeps one blueprint
    /// per application, so each stage has its own id; the Baxter layout is an alternative view of
    /// replay recordings (the robot is logged into the same recording).
    pub fn application_id(self) -> &'static str {
        match self {
            Layout::Ingest => "cdsp-ingest",
            Layout::Learn => "cdsp-learn",
            Layout::Replay | Layout::Baxter => "cdsp-replay",
        }
    }

    /// The timeline the time panel starts on.
    pub fn timeline(self) -> &'static str {
        match self {
            Layout::Ingest => timelines::SAMPLE_TIME,
            Layout::Learn => timelines::ITERATION,
            Layout::Replay => timelines::STEP,
            // The robot moves on its own clock (approach, task segments one after another, slowed ones
            // stretched); the rollouts stay on `step`.
            Layout::Baxter => timelines::ROBOT_TIME,
        }
    }

    /// Builds the blueprint. Each call gives fresh view/container ids (Rerun draws them at random).
    pub fn blueprint(self) -> Blueprint {
        let root = match self {
            Layout::Ingest => Horizontal::new([
                Spatial3DView::new("Skeleton and demonstrations")
                    .with_origin(entities::WORLD)
                    .into(),
                Vertical::new([
                    TimeSeriesView::new("Hand speed")
                        .with_origin(entities::SPEED_PLOTS)
                        .into(),
                    TextDocumentView::new("Ingest summary")
                        .with_origin(entities::INGEST_SUMMARY)
                        .into(),
                ])
                .with_row_shares([2.0, 1.0])
                .into(),
            ])
            .with_column_shares([3.0, 2.0]),
            Layout::Learn => Horizontal::new([
                Vertical::new([
                    TimeSeriesView::new("Objective")
                        .with_origin(entities::OBJECTIVE)
                        .into(),
                    TimeSeriesView::new("Data error")
                        .with_origin(entities::DATA_ERROR)
                        .into(),
                    TimeSeriesView::new("Constraint margin")
                        .with_origin(entities::MARGIN)
                        .into(),
                ])
                .into(),
                Spatial3DView::new("Vector field")
                    .with_origin(entities::WORLD)
                    .into(),
                TextDocumentView::new("Certificate")
                    .with_origin(entities::CERTIFICATE)
                    .into(),
            ])
            .with_column_shares([2.0, 3.0, 2.0]),
            Layout::Replay => Horizontal::new([
                Spatial3DView::new("Scene")
                    .with_origin(entities::WORLD)
                    .into(),
                Vertical::new([
                    TextDocumentView::new("Rollout summary")
                        .with_origin(entities::REPLAY_SUMMARY)
                        .into(),
                    TextLogView::new("Events")
                        .with_origin(entities::EVENTS)
                        .into(),
                ])
                .with_row_shares([2.0, 1.0])
                .into(),
            ])
            .with_column_shares([3.0, 1.0]),
            Layout::Baxter => Horizontal::new([
                Spatial3DView::new("Robot")
                    .with_origin(entities::WORLD)
                    .with_contents([
                        format!("{}/**", entities::ROBOT),
                        format!("{}/**", entities::ROLLOUTS),
                        entities::GOAL.to_string(),
                    ])
                    .into(),
                Vertical::new([
                    TimeSeriesView::new("Joint angles")
                        .with_origin(entities::JOINT_PLOTS)
                        .into(),
                    TextDocumentView::new("Robot report")
                        .with_origin(entities::ROBOT_REPORT)
                        .into(),
                ])
                .with_row_shares([3.0, 1.0])
                .into(),
            ])
            .with_column_shares([3.0, 2.0]),
        };
        let time_panel = TimePanel::new().with_timeline(self.timeline());
        match self {
            // A robot run opens at its end (final pose, whole joint series) with the side panels folded
            // away, so the arm and the plots get the room.
            Layout::Baxter => Blueprint::new(root)
                .with_time_panel(time_panel.with_play_state(PlayState::Following))
                .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
                .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed)),
            _ => Blueprint::new(root).with_time_panel(time_panel),
        }
    }
}
