//! Every option of `rerun-importer-cdsp`: the viewer's importer protocol, each accepted (cdsp uses the
//! recording id and ignores the others, see their help).

use super::Args;
use clap::{CommandFactory, Parser};
use testkit::options::{check_every_option, OptionCase as C};

const CASES: &[C] = &[
    C::accepted("", "path", &["kinect.bag"]),
    C::accepted(
        "",
        "application_id",
        &["kinect.bag", "--application-id", "rerun_example"],
    ),
    C::accepted(
        "",
        "opened_application_id",
        &["kinect.bag", "--opened-application-id", "app"],
    ),
    C::accepted("", "recording_id", &["kinect.bag", "--recording-id", "abc"]),
    C::accepted(
        "",
        "opened_recording_id",
        &["kinect.bag", "--opened-recording-id", "abc"],
    ),
    C::accepted(
        "",
        "entity_path_prefix",
        &["kinect.bag", "--entity-path-prefix", "/world"],
    ),
    C::accepted("", "static_", &["kinect.bag", "--static"]),
    C::accepted(
        "",
        "time_sequence",
        &["kinect.bag", "--time_sequence", "frame=3"],
    ),
    C::accepted(
        "",
        "time_duration_nanos",
        &["kinect.bag", "--time_duration_nanos", "t=10"],
    ),
    C::accepted(
        "",
        "time_timestamp_nanos",
        &["kinect.bag", "--time_timestamp_nanos", "t=10"],
    ),
    C::accepted("", "help", &["--help"]),
    C::accepted("", "version", &["--version"]),
];

#[test]
fn every_option_of_the_importer_protocol_is_accepted() {
    check_every_option("rerun-importer-cdsp", Args::command(), CASES, |argv| {
        Args::try_parse_from(argv).map(drop)
    });
}
