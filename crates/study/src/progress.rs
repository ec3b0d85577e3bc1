//! Progress reporting seam: the engine calls a [`Progress`]; the CLI decides how to show
//! it (a bar on a terminal, plain lines otherwise, nothing with --quiet), and may ask the
//! run to stop ([`Progress::cancelled`]: the Python module's Ctrl-C).

/// Receives progress from worker threads.
pub trait Progress: Sync {
    /// The run starts: `total` jobs of which `done` are already complete (resume).
    fn start(&self, total: u64, done: u64);
    /// `n` more jobs are complete.
    fn advance(&self, n: u64);
    /// The run ended.
    fn finish(&self);
    /// True once the front end wants the run to stop: no job starts after it, a chunk
    /// whose jobs are not all done is not written, and the run ends with
    /// [`crate::StudyError::Interrupted`] (the folder resumes). The CLI never asks: a
    /// signal ends the process, with the same effect on the folder.
    fn cancelled(&self) -> bool {
        false
    }
}

/// Reports nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Progress for Silent {
    fn start(&self, _: u64, _: u64) {}
    fn advance(&self, _: u64) {}
    fn finish(&self) {}
}
