//! Replacing an earlier run's output file by a new one (a new inode) instead of truncating
//! it in place.

use std::path::Path;

/// Makes way for a new file at `path`: an earlier run's file there is renamed out of the way
/// (to `.NAME.replaced-PID`) and deleted on a thread of its own, so the new file is a new
/// inode.  Opening the old one with `O_TRUNC` instead costs the run time it spends waiting:
/// the kernel must finish writing back the old pages before it frees them, and ext4
/// (`auto_da_alloc`) flushes a truncated-and-rewritten file when it is closed: a sizeable
/// part of a rerun into the same folder (`bench/results/`, "replacing files").  A reader that has the old
/// file open (a viewer, a replay) keeps reading it whole instead of seeing it cut.
///
/// The deletion is waited for when the returned [`Replaced`] is dropped (the sink holds it
/// for the run), so a finished run leaves nothing behind; leftovers of a process killed in
/// between are deleted by the next run that makes way for the same name.  Anything but a
/// regular file (missing, a symlink, a device), and a file the folder does not let us rename,
/// is left to the file's creation to open or refuse as before.
pub fn make_way(path: &Path) -> std::io::Result<Replaced> {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name()) else { return Ok(Replaced(None)) };
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let prefix = format!(".{}.replaced-", name.to_string_lossy());
    // Leftovers of killed runs (no other file has this prefix: it is ours).
    let mut doomed: Vec<_> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .map(|e| e.path())
        .collect();
    // Only a file this process could have truncated is moved: renaming needs no write
    // permission on the file, and a write-protected result must stay refused, not deleted.
    let replaceable = std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file())
        && std::fs::OpenOptions::new().write(true).open(path).is_ok();
    if replaceable {
        let to = dir.join(format!("{prefix}{}", std::process::id()));
        // A folder that takes no new names (a writable file in a read-only folder): the
        // file is truncated in place, as before.
        if std::fs::rename(path, &to).is_ok() {
            doomed.push(to);
        }
    }
    if doomed.is_empty() {
        return Ok(Replaced(None));
    }
    let sweep = move || {
        for p in &doomed {
            let _ = std::fs::remove_file(p);
        }
    };
    match std::thread::Builder::new().name("replaced-file".into()).spawn(sweep.clone()) {
        Ok(h) => Ok(Replaced(Some(h))),
        // No thread to spare: delete them here.
        Err(_) => {
            sweep();
            Ok(Replaced(None))
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_is_moved_away_and_deleted_and_anything_else_is_left_alone() {
        let dir = std::env::temp_dir().join(format!("cablesim-make-way-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (file, link, stale) = (dir.join("r.mcap"), dir.join("l.mcap"), dir.join(".r.mcap.replaced-1"));
        // Nothing there: nothing to do.
        drop(make_way(&file).unwrap());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        // A file (and a killed run's leftover): both gone once the deletion is waited for,
        // the name free for the new file.
        std::fs::write(&file, "old").unwrap();
        std::fs::write(&stale, "left by a killed run").unwrap();
        let replaced = make_way(&file).unwrap();
        assert!(!file.exists(), "moved out of the way at once");
        drop(replaced);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "deleted, with the leftover");
        // A leftover with nothing to replace: swept too.
        std::fs::write(&stale, "left by a killed run").unwrap();
        drop(make_way(&file).unwrap());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "the leftover swept");
        // A symlink is the creation's business (it opens the target, as before).
        std::fs::write(&file, "target").unwrap();
        std::os::unix::fs::symlink(&file, &link).unwrap();
        drop(make_way(&link).unwrap());
        assert_eq!(std::fs::read_to_string(&link).unwrap(), "target");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
