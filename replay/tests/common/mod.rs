//! Shared set-up of the replay tests: requests over analytic fields.
#![allow(dead_code)]

use model::integrate::{Method, StopRule};
use replay::generate::{FieldSource, Plan, Request, Settings};
use replay::obstacles::Scene;
use replay::perturb::PerturbSpec;
use replay::starts::{Aabb, StartSpec};
use replay::Certification;
use replay::GoalField;
use std::path::Path;
use std::process::{Command, Output};

pub fn settings(starts: StartSpec, goal: Option<Vec<f64>>, start_box: Aabb) -> Settings {
    Settings {
        plan: Plan::Starts { starts, goal },
        method: Method::Rk4 { step_s: 0.01 },
        stop: StopRule {
            goal_tolerance: 1e-3,
            time_limit_s: 60.0,
        },
        seed: 7,
        perturbations: Vec::<PerturbSpec>::new(),
        workspace: None,
        start_box: Some(start_box),
        start_margin: 0.25,
        speed_limits: None,
    }
}

pub fn request<'a>(
    field: &'a dyn GoalField,
    settings: Settings,
    scene: Option<Scene>,
) -> Request<'a> {
    Request {
        field,
        demos: Vec::new(),
        frame_id: "world".into(),
        space: formats::StateSpace::Cartesian,
        scene,
        settings,
        source: FieldSource {
            model_path: None,
            model_sha256: None,
            certification: Certification::Analytic {
                description: "linear test field".into(),
            },
            lineage: None,
        },
    }
}

pub fn scene(text: &str) -> Scene {
    Scene::parse(text, Path::new("scene.toml")).expect("test scene parses")
}

pub fn cube(min: f64, max: f64, dim: usize) -> Aabb {
    let mut b = Aabb {
        min: [0.0; model::MAX_DIM],
        max: [0.0; model::MAX_DIM],
    };
    for i in 0..dim {
        b.min[i] = min;
        b.max[i] = max;
    }
    b
}

/// Runs a command and returns its output, failing the test with its stderr if it did not succeed.
pub fn run_ok(cmd: &mut Command) -> Output {
    let out = testkit::output(cmd);
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
