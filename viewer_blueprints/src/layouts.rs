//! The viewer layouts (Rerun blueprints) of cdsp's recordings, built with Rerun's blueprint API.
//! The tools embed them in what they log; `write-blueprints` saves them as `.rbl` files.

use crate::entities::{self, timelines};
use re_sdk::blueprint::components::{PanelState, PlayState};
use re_sdk::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel,
    Spatial3DView, TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use re_sdk::external::re_log_types::BlueprintActivationCommand;
use re_sdk::log::{Chunk, LogMsg, RowId};
use re_sdk::{
    EntityPath, RecordingStream, RecordingStreamBuilder, RecordingStreamResult, StoreKind,
};
use re_sdk::{TimePoint, Timeline};
use re_sdk_types::blueprint::archetypes::PlotLegend;

/// One layout per stage, plus the robot view of a replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Layout {
    /// `cdsp-ingest`: the skeleton, the chosen joint and the demonstrations cut from it.
    Ingest,
    /// `cdsp-learn`: the fit's objective, data error and constraint margin per iteration, the vector
    /// field and the certificate.
    Learn,
    /// `cdsp-replay`: the scene of rollouts, their summary and the events log.
    Replay,
    /// A replay's robot run: the Baxter arm with the rollouts and the goal, its joint angles and report.
    Baxter,
    /// `cdsp-replay` of a joint-space model without a robot: every joint of the demonstrations and rollouts
    /// over time, the rollouts' summary and the events log.
    JointReplay,
}

impl Layout {
    /// Every layout, in declaration order.
    pub const ALL: [Layout; 5] = [
        Layout::Ingest,
        Layout::Learn,
        Layout::Replay,
        Layout::Baxter,
        Layout::JointReplay,
    ];

    /// Short name, also the `.rbl` file stem.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Ingest => "ingest",
            Layout::Learn => "learn",
            Layout::Replay => "replay",
            Layout::Baxter => "baxter",
            Layout::JointReplay => "joint_replay",
        }
    }

    /// The `.rbl` file name `write-blueprints` saves the layout as.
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
            Layout::Replay | Layout::Baxter | Layout::JointReplay => "cdsp-replay",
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
            // Demonstrations and rollouts, each from its own start.
            Layout::JointReplay => timelines::SAMPLE_TIME,
        }
    }

    /// Sends the layout to `stream`'s viewer or file.
    pub fn send(
        self,
        stream: &RecordingStream,
        activation: BlueprintActivation,
    ) -> RecordingStreamResult<()> {
        let (messages, command) = self.messages(activation)?;
        stream.send_blueprint(messages, command);
        Ok(())
    }

    /// The blueprint store's messages and the command that activates it. Each call gives fresh
    /// view/container ids (Rerun draws them at random).
    ///
    /// Rerun 0.36's Rust blueprint API has no setting for a time series view's legend (Python's
    /// `plot_legend`); a legend is a property entity `<view>/PlotLegend` of the blueprint store, so it is
    /// added to the store's messages here.
    pub fn messages(
        self,
        activation: BlueprintActivation,
    ) -> RecordingStreamResult<(Vec<LogMsg>, BlueprintActivationCommand)> {
        let (blueprint, hidden_legends) = self.blueprint();
        let (stream, storage) = RecordingStreamBuilder::new(self.application_id())
            .recording_id("cdsp-blueprint")
            .memory()?;
        blueprint.send(&stream, activation)?;
        let mut messages = Vec::new();
        let mut command = None;
        for message in storage.take() {
            match message {
                LogMsg::BlueprintActivationCommand(c) => command = Some(c),
                m if m.store_id().kind() == StoreKind::Blueprint => messages.push(m),
                _ => {}
            }
        }
        let command = command.expect("Blueprint::send ends with its activation command");
        // Blueprint data is logged at `blueprint` = 0, as the SDK does.
        let at = TimePoint::from([(Timeline::new_sequence("blueprint"), 0)]);
        for view in hidden_legends {
            let legend = Chunk::builder(view.join(&EntityPath::from_single_string("PlotLegend")))
                .with_archetype(
                    RowId::new(),
                    at.clone(),
                    &PlotLegend::new().with_visible(false),
                )
                .build()?;
            messages.push(LogMsg::ArrowMsg(
                command.blueprint_id.clone(),
                legend.to_arrow_msg()?,
            ));
        }
        Ok((messages, command))
    }

    /// The blueprint, and the blueprint paths of the views whose legend is hidden.
    fn blueprint(self) -> (Blueprint, Vec<EntityPath>) {
        let mut hidden_legends = Vec::new();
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
                summary_and_events(),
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
                    // 14 joints and their 28 limit lines: a legend would cover the plot (hovering a
                    // line names it).
                    without_legend(
                        TimeSeriesView::new("Joint angles").with_origin(entities::JOINT_PLOTS),
                        &mut hidden_legends,
                    ),
                    TextDocumentView::new("Robot report")
                        .with_origin(entities::ROBOT_REPORT)
                        .into(),
                ])
                .with_row_shares([3.0, 1.0])
                .into(),
            ])
            .with_column_shares([3.0, 2.0]),
            Layout::JointReplay => Horizontal::new([
                // Up to 8 joints × (demonstrations + rollouts): hovering a line names it.
                without_legend(
                    TimeSeriesView::new("Joint coordinates")
                        .with_origin(entities::COORDINATE_PLOTS),
                    &mut hidden_legends,
                ),
                summary_and_events(),
            ])
            .with_column_shares([3.0, 1.0]),
        };
        let time_panel = TimePanel::new().with_timeline(self.timeline());
        let blueprint = match self {
            // A robot run opens at its end (final pose, whole joint series) with the side panels folded
            // away, so the arm and the plots get the room.
            Layout::Baxter => Blueprint::new(root)
                .with_time_panel(time_panel.with_play_state(PlayState::Following))
                .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
                .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed)),
            _ => Blueprint::new(root).with_time_panel(time_panel),
        };
        (blueprint, hidden_legends)
    }
}

/// A replay's rollout summary above its events log.
fn summary_and_events() -> ContainerLike {
    Vertical::new([
        TextDocumentView::new("Rollout summary")
            .with_origin(entities::REPLAY_SUMMARY)
            .into(),
        TextLogView::new("Events")
            .with_origin(entities::EVENTS)
            .into(),
    ])
    .with_row_shares([2.0, 1.0])
    .into()
}

/// `view`, noting its blueprint path in `hidden` so that [`Layout::messages`] hides its legend.
fn without_legend(view: TimeSeriesView, hidden: &mut Vec<EntityPath>) -> ContainerLike {
    let view = ContainerLike::from(view);
    if let ContainerLike::View(v) = &view {
        hidden.push(v.blueprint_path());
    }
    view
}
