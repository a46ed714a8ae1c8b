//! Noticing whether a file was opened, by anyone: Linux's inotify reports every
//! open (`IN_OPEN`) and read (`IN_ACCESS`) of a watched file or of a file in a
//! watched folder, whatever process makes it (the `lightsum` binary a test runs
//! included) and whatever path it went by (a symbolic link, `..`). File permissions
//! would prove nothing: the tests run as root.

use std::ffi::CString;
use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};

/// An inotify instance watching some files and folders.
pub struct OpenWatch {
    fd: i32,
    watched: Vec<(i32, PathBuf)>,
}

impl OpenWatch {
    /// Watches `paths` (files, or folders: then every file in them) from now on.
    pub fn new(paths: &[&Path]) -> Self {
        // SAFETY: plain system calls on an fd this struct owns and a NUL-ended path.
        let fd = unsafe { libc::inotify_init1(libc::IN_NONBLOCK | libc::IN_CLOEXEC) };
        assert!(
            fd >= 0,
            "inotify_init1: {}",
            std::io::Error::last_os_error()
        );
        let mut watched = Vec::new();
        for p in paths {
            let c = CString::new(p.as_os_str().as_bytes()).unwrap();
            let wd =
                unsafe { libc::inotify_add_watch(fd, c.as_ptr(), libc::IN_OPEN | libc::IN_ACCESS) };
            assert!(
                wd >= 0,
                "inotify_add_watch {}: {}",
                p.display(),
                std::io::Error::last_os_error()
            );
            watched.push((wd, p.to_path_buf()));
        }
        Self { fd, watched }
    }

    /// What was opened or read since the last call (a folder's files by their path
    /// in it; a watched folder itself when it was listed).
    pub fn events(&mut self) -> Vec<PathBuf> {
        let mut out = Vec::new();
        let mut buf = vec![0u8; 64 * 1024];
        loop {
            // SAFETY: reads into a buffer of the length given.
            let n = unsafe { libc::read(self.fd, buf.as_mut_ptr().cast(), buf.len()) };
            if n <= 0 {
                break; // EAGAIN: nothing more queued
            }
            let mut at = 0usize;
            while at + 16 <= n as usize {
                let wd = i32::from_ne_bytes(buf[at..at + 4].try_into().unwrap());
                let len = u32::from_ne_bytes(buf[at + 12..at + 16].try_into().unwrap()) as usize;
                let name = &buf[at + 16..at + 16 + len];
                let name = &name[..name.iter().position(|&b| b == 0).unwrap_or(len)];
                let base = self
                    .watched
                    .iter()
                    .find(|w| w.0 == wd)
                    .map(|w| w.1.clone())
                    .unwrap_or_default();
                out.push(if name.is_empty() {
                    base
                } else {
                    base.join(std::ffi::OsStr::from_bytes(name))
                });
                at += 16 + len;
            }
        }
        out.sort();
        out.dedup();
        out
    }

    /// Fails if anything watched was opened or read; then shows that the watch works
    /// here by opening each watched file itself and seeing the open reported.
    pub fn assert_never_opened(&mut self, what: &str) {
        let events = self.events();
        assert!(
            events.is_empty(),
            "{what}: files outside the scene's folder were opened: {events:?}"
        );
        self.assert_notices_opens();
    }

    /// Opens every watched file (not folder) and checks each open is reported.
    pub fn assert_notices_opens(&mut self) {
        let files: Vec<PathBuf> = self
            .watched
            .iter()
            .map(|w| w.1.clone())
            .filter(|p| p.is_file())
            .collect();
        for f in &files {
            drop(std::fs::File::open(f).unwrap());
        }
        let seen = self.events();
        for f in &files {
            assert!(
                seen.contains(f),
                "the watch missed an open of {}: {seen:?}",
                f.display()
            );
        }
    }
}

impl Drop for OpenWatch {
    fn drop(&mut self) {
        // SAFETY: the fd is this struct's.
        unsafe { libc::close(self.fd) };
    }
}
