//! Content hashes that tie every output to the exact inputs it was made from (the `sha256` of every
//! provenance: `formats::SourceRef`, `model::Provenance`, the lineage of a rollouts file).

use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

/// Lower-case hex SHA-256 of a byte slice.
pub fn sha256_hex(data: &[u8]) -> String {
    hex::encode(Sha256::digest(data))
}

/// How much of a mapped file is hashed before its pages are handed back.
const PIECE: usize = 8 << 20;

/// Lower-case hex SHA-256 of a file, streamed (inputs may be larger than memory).
///
/// A regular file is hashed through a read-only map, a piece at a time, each piece's pages handed back
/// once hashed: reading it into a buffer would copy every byte out of the page cache first, which on a
/// large bag costs about as much as the hashing. Other files (pipes, devices) are read.
pub fn sha256_file(path: &Path) -> std::io::Result<String> {
    let file = std::fs::File::open(path)?;
    if !file.metadata()?.is_file() {
        return sha256_read(file);
    }
    // SAFETY: the map is read-only, private and lives only during this call; cdsp never writes its
    // inputs. If another process truncates the file meanwhile, reads may fault, as in the bag reader.
    #[allow(unsafe_code)]
    let map = match unsafe { memmap2::Mmap::map(&file) } {
        Ok(map) => map,
        // An empty file cannot be mapped; some file systems map nothing.
        Err(_) => return sha256_read(file),
    };
    let _ = map.advise(memmap2::Advice::Sequential);
    let mut hasher = Sha256::new();
    for (i, piece) in map.chunks(PIECE).enumerate() {
        hasher.update(piece);
        // SAFETY: the pages of a private, read-only, never-written map are clean copies of the file:
        // dropping them only means that a later access reads the file again (none follows here).
        #[allow(unsafe_code)]
        let _ = unsafe {
            map.unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, i * PIECE, piece.len())
        };
    }
    Ok(hex::encode(hasher.finalize()))
}

fn sha256_read(mut file: std::fs::File) -> std::io::Result<String> {
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(hex::encode(hasher.finalize()))
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_file_hashes_as_its_bytes_whether_mapped_or_read() {
        let dir = tempfile::tempdir().unwrap();
        // Empty (not mappable), under one piece, and over a piece with a remainder.
        for len in [0, 1000, super::PIECE + 12_345] {
            let bytes: Vec<u8> = (0..len).map(|i| (i * 7 % 251) as u8).collect();
            let path = dir.path().join(format!("f{len}"));
            std::fs::write(&path, &bytes).unwrap();
            let want = super::sha256_hex(&bytes);
            assert_eq!(super::sha256_file(&path).unwrap(), want, "{len} bytes");
            let file = std::fs::File::open(&path).unwrap();
            assert_eq!(super::sha256_read(file).unwrap(), want, "{len} bytes read");
        }
        assert!(super::sha256_file(&dir.path().join("missing")).is_err());
    }

    #[test]
    fn known_digest() {
        assert_eq!(
            super::sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
