//! Replacing an earlier run's output file by a new one (a new inode) instead of truncating
//! it in place.

use std::path::Path;

/// Makes way for a new file at `path`: an earlier run's file there is renamed out of the way
/// (to `.NAME.replaced-PID`) and deleted on a thread of its own, so the new file is a new
/// inode.  Opening the old one with `O_TRUNC` instead costs the run time it spends waiting:
/// the kernel must finish writing back the old pages before it frees them (24 and 40 ms
/// for the main job's two files), and ext4 (`auto_da_alloc`) flushes a truncated-and-rewritten
/// file when it is closed (51 ms for the archive): about 0.2 s of a 1.4 s run, measured with
/// `strace -T` on rerunning the main job into the same folder.  A reader that has the old
/// file open (a viewer, a replay) keeps reading it whole instead of seeing it cut.
///
/// The deletion is waited for when the returned [`Replaced`] is dropped (the sink holds it
/// for the run), so a finished run leaves nothing behind; leftovers of a process killed in
/// between are deleted by the next run that makes way for the same name.  Anything but a
/// regular file (missing, a symlink, a device) is left to the file's creation to open or
/// refuse as before.
pub fn make_way(path: &Path) -> std::io::Result<Replaced> {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name()) else { return Ok(Replaced(None)) };
    if !std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file()) {
        return Ok(Replaced(None));
    }
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let prefix = format!(".{}.replaced-", name.to_string_lossy());
    let doomed = dir.join(format!("{prefix}{}", std::process::id()));
    std::fs::rename(path, &doomed)?;
    let dir = dir.to_path_buf();
    let sweep = move || {
        let _ = std::fs::remove_file(&doomed);
        // Leftovers of killed runs (no other file has this prefix: it is ours).
        for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    };
    Ok(Replaced(Some(std::thread::Builder::new().name("replaced-file".into()).spawn(sweep)?)))
}

/// The deletion of a file [`make_way`] replaced; dropping this waits for it.
#[derive(Debug, Default)]
pub struct Replaced(Option<std::thread::JoinHandle<()>>);

impl Drop for Replaced {
    fn drop(&mut self) {
        if let Some(h) = self.0.take() {
            let _ = h.join();
        }
    }
}
