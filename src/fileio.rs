//! Reading the files a scene names (included scene files, meshes, images, spectra, BSDF and
//! lens tables) without trusting them: only regular files are read, and no more than the size
//! the file system reports, so that a device (`/dev/zero`), a pipe or a file that keeps growing
//! cannot make the reader run until memory is gone.

use std::io::{self, Read};
use std::path::Path;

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
}
