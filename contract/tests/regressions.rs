//! Inputs found by fuzzing (docs/robustness.md) that once crashed the MCAP reader.

use contract::McapFile;
use std::path::Path;

/// A demos.mcap damaged by the fuzzer (target `demos_mcap`): a record inside a zstd chunk claims
/// 8 314 879 865 547 391 007 bytes, and `mcap` 0.26's message stream reserved that much before
/// decompressing, aborting the process. The chunks are now checked (decompressed, bounded by their
/// claimed size) before `mcap` reads them.
#[test]
fn a_compressed_chunk_whose_record_claims_8_eb_is_an_error() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/inner_record_claims_8eb.mcap");
    let result = McapFile::open(&path).and_then(|f| f.for_each_message(|_, _, _| Ok(())));
    let err = result
        .expect_err("the damaged file must be refused")
        .to_string();
    assert!(err.contains("is a damaged MCAP file"), "{err}");
    assert!(err.contains("more than the chunk holds"), "{err}");
}

/// The chunk check still accepts what cdsp writes: a zstd-chunked file round-trips.
#[test]
fn chunks_written_by_cdsp_pass_the_check() {
    use contract::msgs::{Header, PointStamped};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ok.mcap");
    let out = contract::AtomicOutput::create(&path, &[]).unwrap();
    let mut w = contract::Ros2McapWriter::new(out).unwrap();
    for k in 0..5000u64 {
        let m = PointStamped {
            header: Header::new(k, "base"),
            point: [k as f64, 0.0, 1.0],
        };
        w.write("/p", k, &m).unwrap();
    }
    w.finish().unwrap().commit().unwrap();
    let file = McapFile::open(&path).unwrap();
    let mut n = 0;
    file.for_each_message(|_, _, _| {
        n += 1;
        Ok(())
    })
    .unwrap();
    assert_eq!(n, 5000);
}
