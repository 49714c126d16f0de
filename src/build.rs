//! Build script: the fingerprint of the source the rig is built from (`RIG_SOURCE_ID`).
//!
//! A shard report records it, and `rig merge` refuses shards of another source: the version
//! number alone does not tell two commits apart, and a change anywhere in the code may change
//! the results that a merge must reproduce byte for byte. The fingerprint covers `src/` (every
//! file, by path and content), `Cargo.toml` and `Cargo.lock` (the dependencies' versions).
//!
//! It is a 64-bit FNV-1a hash: an equality check between builds, not a security measure, and
//! small enough not to need a crate of its own in the build.

use std::path::{Path, PathBuf};

fn main() {
    for watched in ["src", "Cargo.toml", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={watched}");
    }
    let mut files = Vec::new();
    collect(Path::new("src"), &mut files);
    files.sort();
    files.extend(["Cargo.toml", "Cargo.lock"].map(PathBuf::from));
    let mut hash = Fnv::default();
    for file in &files {
        // A file that cannot be read (Cargo.lock before the first build) counts as empty.
        let contents = std::fs::read(file).unwrap_or_default();
        let name = file.to_string_lossy().replace('\\', "/");
        hash.write(name.as_bytes());
        hash.write(&(contents.len() as u64).to_le_bytes());
        hash.write(&contents);
    }
    println!("cargo:rustc-env=RIG_SOURCE_ID={:016x}", hash.0);
}

/// Every file under `dir`, recursively.
fn collect(dir: &Path, files: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect(&path, files);
        } else {
            files.push(path);
        }
    }
}

/// FNV-1a, 64 bits.
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
}
