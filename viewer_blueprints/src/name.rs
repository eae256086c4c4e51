//! What a cdsp recording is called in the viewer. Its sources panel lists recordings by name, and it merges
//! recordings that share an id; neither may depend on the directory the files happen to lie in.

use crate::layouts::Layout;
use std::path::Path;

/// Input file names shown in a name; more inputs are counted ("a.mcap b.mcap +3 more").
const NAMED_FILES: usize = 2;

/// A recording's name, `cdsp-replay model.mcap` (the stage, then the file names of its inputs), and its id,
/// `cdsp-replay:model.mcap:<16 hex digits>`. The digits hash the inputs' contents, so the id is the same for
/// every run on the same inputs, on any machine, and differs between inputs that only share a file name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingName {
    /// The name shown in the viewer's sources panel.
    pub name: String,
    /// The recording id; recordings with the same id are merged by the viewer.
    pub id: String,
}

impl RecordingName {
    /// A name and id as given.
    pub fn new(name: impl Into<String>, id: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            id: id.into(),
        }
    }

    /// The name of a recording made from `inputs`: each input's path and the SHA-256 (hex) of its bytes.
    pub fn of_inputs(layout: Layout, inputs: &[(&Path, &str)]) -> Self {
        let stage = layout.application_id();
        let mut files: Vec<String> = inputs
            .iter()
            .take(NAMED_FILES)
            .map(|(path, _)| file_name(path))
            .collect();
        if inputs.len() > NAMED_FILES {
            files.push(format!("+{} more", inputs.len() - NAMED_FILES));
        }
        let hashes: Vec<&str> = inputs.iter().map(|(_, sha256)| *sha256).collect();
        let digest = contract::sha256_hex(hashes.join(",").as_bytes());
        Self {
            name: format!("{stage} {}", files.join(" ")),
            id: format!("{stage}:{}:{}", files.join(","), &digest[..16]),
        }
    }

    /// The same name, logged into the recording `id` (an importer adds to the recording the viewer chose).
    pub fn with_id(self, id: String) -> Self {
        Self { id, ..self }
    }
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: &str = "3f2a9c1b0d4e5f60718293a4b5c6d7e8f90112233445566778899aabbccddeeff";
    const B: &str = "0000000000000000000000000000000000000000000000000000000000000001";

    #[test]
    fn names_and_ids_hold_file_names_not_directories() {
        let n = RecordingName::of_inputs(
            Layout::Replay,
            &[(Path::new("/tmp/.tmpXYZ/run/model.mcap"), A)],
        );
        assert_eq!(n.name, "cdsp-replay model.mcap");
        assert!(n.id.starts_with("cdsp-replay:model.mcap:"), "{}", n.id);
        assert!(!n.id.contains("tmp") && !n.id.contains('/'), "{}", n.id);
        assert_eq!(n.id.len(), "cdsp-replay:model.mcap:".len() + 16);
    }

    #[test]
    fn the_id_follows_the_contents_not_the_place() {
        let here = RecordingName::of_inputs(Layout::Learn, &[(Path::new("a/demos.mcap"), A)]);
        let there = RecordingName::of_inputs(Layout::Learn, &[(Path::new("b/demos.mcap"), A)]);
        let other = RecordingName::of_inputs(Layout::Learn, &[(Path::new("a/demos.mcap"), B)]);
        assert_eq!(here, there);
        assert_ne!(here.id, other.id);
        assert_eq!(here.name, other.name);
    }

    #[test]
    fn many_inputs_are_counted() {
        let inputs: Vec<(&Path, &str)> = ["a.mcap", "b.mcap", "c.mcap", "d.mcap"]
            .iter()
            .map(|f| (Path::new(*f), A))
            .collect();
        let n = RecordingName::of_inputs(Layout::Learn, &inputs);
        assert_eq!(n.name, "cdsp-learn a.mcap b.mcap +2 more");
    }
}
