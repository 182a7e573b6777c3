//! Reading the files a scene names (included scene files, meshes, images, spectra, BSDF and
//! lens tables) without trusting them: only regular files are read, and no more than the size
//! the file system reports, so that a device (`/dev/zero`), a pipe or a file that keeps growing
//! cannot make the reader run until memory is gone.

use crate::integrators::sppm::state::{fnv1a, FNV_PRIME, FNV_START};
use std::cell::Cell;
use std::io::{self, Read};
use std::path::Path;

thread_local! {
    /// While a [`ContentHash`] is alive on this thread: the hash of what has been read.
    static READS: Cell<Option<u64>> = const { Cell::new(None) };
}

/// While alive, every file that [`read_regular_file`] reads on this thread (scene files, meshes,
/// images, spectra, BSDF and lens tables) is folded, with its length, into a hash of contents:
/// the scene builder keeps one, so that a checkpoint's scene hash changes when any file the
/// scene reads changes, not only its text. The scene is built on one thread; a guard started
/// inside another folds its hash into the outer one when dropped.
#[derive(Debug)]
pub struct ContentHash {
    outer: Option<u64>,
}

impl ContentHash {
    /// Starts hashing this thread's reads.
    pub fn start() -> Self {
        ContentHash {
            outer: READS.replace(Some(FNV_START)),
        }
    }

    /// The hash of the contents read since [`ContentHash::start`], in the order read.
    pub fn value(&self) -> u64 {
        READS.get().unwrap_or(FNV_START)
    }
}

impl Drop for ContentHash {
    fn drop(&mut self) {
        let inner = READS.replace(self.outer);
        if let (Some(outer), Some(inner)) = (self.outer, inner) {
            READS.set(Some(hash_words(outer, &inner.to_le_bytes())));
        }
    }
}

/// FNV-1a's step over 8-byte words (the tail byte by byte): a file of hundreds of megabytes
/// hashes in well under a second. Every step is a bijection of the state, so any one changed
/// word changes the result.
fn hash_words(mut h: u64, bytes: &[u8]) -> u64 {
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        let mut v = [0u8; 8];
        v.copy_from_slice(w);
        h = (h ^ u64::from_le_bytes(v)).wrapping_mul(FNV_PRIME);
    }
    fnv1a(h, words.remainder())
}

/// Folds a file's bytes into this thread's [`ContentHash`], if one is alive.
fn record(bytes: &[u8]) {
    if let Some(h) = READS.get() {
        let h = hash_words(h, &(bytes.len() as u64).to_le_bytes());
        READS.set(Some(hash_words(h, bytes)));
    }
}

/// The bytes of the regular file at `path`. Devices, pipes, sockets and directories are
/// refused with an error that says so.
pub fn read_regular_file(path: &Path) -> io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, pipe or socket)"
        };
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("it is {what}"),
        ));
    }
    let len = meta.len();
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    bytes.try_reserve_exact(len as usize).map_err(|_| {
        io::Error::new(
            io::ErrorKind::OutOfMemory,
            format!("{len} bytes do not fit in memory"),
        )
    })?;
    // Read what the size says (a file that grows meanwhile is cut there).
    file.take(len).read_to_end(&mut bytes)?;
    record(&bytes);
    Ok(bytes)
}

/// [`read_regular_file`] as text (invalid UTF-8 replaced).
pub fn read_regular_text(path: &Path) -> io::Result<String> {
    Ok(String::from_utf8_lossy(&read_regular_file(path)?).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_and_directories_are_refused() {
        for p in ["/dev/zero", "/dev/null", "/tmp"] {
            if Path::new(p).exists() {
                let e = read_regular_file(Path::new(p)).unwrap_err();
                assert_eq!(e.kind(), io::ErrorKind::InvalidInput, "{p}: {e}");
            }
        }
        let f = std::env::temp_dir().join(format!("caustica-fileio-{}", std::process::id()));
        std::fs::write(&f, b"abc").unwrap();
        assert_eq!(read_regular_file(&f).unwrap(), b"abc");
        let _ = std::fs::remove_file(&f);
    }

    #[test]
    fn the_content_hash_sees_every_read_and_only_while_alive() {
        let dir = std::env::temp_dir().join(format!("caustica-fileio-h-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b) = (dir.join("a"), dir.join("b"));
        std::fs::write(&a, b"mesh data 1").unwrap();
        std::fs::write(&b, b"texture").unwrap();
        let hash_of = |paths: &[&Path]| {
            let h = ContentHash::start();
            for p in paths {
                read_regular_file(p).unwrap();
            }
            h.value()
        };
        let ab = hash_of(&[&a, &b]);
        assert_eq!(ab, hash_of(&[&a, &b]));
        assert_ne!(ab, hash_of(&[&b, &a]));
        assert_ne!(ab, hash_of(&[&a]));
        std::fs::write(&b, b"texturf").unwrap();
        assert_ne!(ab, hash_of(&[&a, &b]));
        // Boundaries count: the same bytes split differently between files differ.
        std::fs::write(&a, b"mesh data 1t").unwrap();
        std::fs::write(&b, b"exturf").unwrap();
        let moved = hash_of(&[&a, &b]);
        std::fs::write(&a, b"mesh data 1").unwrap();
        std::fs::write(&b, b"texturf").unwrap();
        assert_ne!(moved, hash_of(&[&a, &b]));
        // Nothing is recorded without a guard, and an inner guard folds into the outer one.
        read_regular_file(&a).unwrap();
        assert_eq!(READS.get(), None);
        let outer = ContentHash::start();
        let before = outer.value();
        {
            let inner = ContentHash::start();
            read_regular_file(&a).unwrap();
            assert_ne!(inner.value(), FNV_START);
        }
        assert_ne!(outer.value(), before);
        drop(outer);
        assert_eq!(READS.get(), None);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
