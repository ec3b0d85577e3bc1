//! Progress reporting seam: the engine calls a [`Progress`]; the CLI decides how to show
//! it (a bar on a terminal, plain lines otherwise, nothing with --quiet).

/// Receives progress from worker threads.
pub trait Progress: Sync {
    /// The run starts: `total` jobs of which `done` are already complete (resume).
    fn start(&self, total: u64, done: u64);
    /// `n` more jobs are complete.
    fn advance(&self, n: u64);
    /// The run ended.
    fn finish(&self);
}

/// Reports nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Progress for Silent {
    fn start(&self, _: u64, _: u64) {}
    fn advance(&self, _: u64) {}
    fn finish(&self) {}
}
