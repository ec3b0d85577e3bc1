//! A cell's values of one metric in bounded memory, for its exact statistics.
//!
//! [`crate::stats::describe`] sums in sorted order (the mean and the spread do not
//! depend on the order the jobs arrived) and reads exact order statistics, so a cell's
//! figures need its values in sorted order, all of them: a histogram or a bracket of the
//! quantiles would give the quantiles but not the same bits of the mean. [`Spill`] is an
//! external merge sort: it holds at most `cap` values, writes each full buffer as a
//! sorted run (raw little-endian f64) to a file, and at the end merges the runs and the
//! last buffer into one sorted stream, twice ([`crate::stats::describe_sorted`]). A
//! cell that fits in the buffer never touches the disk; either way the figures are the
//! same arithmetic on the same sequence, so the same bits (tested against `describe`).
//!
//! Memory: `cap` values plus, while merging, one read buffer of [`READ_BUFFER`] bytes
//! per run. Disk: 8 bytes per finite value, removed when the [`Spill`] is dropped.

use std::cell::RefCell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::StudyError;
use crate::stats::{Describe, describe_sorted};

/// Values a [`Spill`] holds in memory before it writes a sorted run (1 MiB of f64).
pub const DEFAULT_CAP: usize = 1 << 17;

/// Bytes of each run's read buffer while merging.
pub const READ_BUFFER: usize = 64 * 1024;

/// The finite values of one metric of one cell, in at most `cap` values of memory.
#[derive(Debug)]
pub struct Spill {
    dir: Arc<Path>,
    id: u64,
    cap: usize,
    buf: Vec<f64>,
    runs: Vec<PathBuf>,
    n: usize,
}

/// An order-preserving map of an f64 to a u64 ([`f64::total_cmp`]'s key).
fn key(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 { !b } else { b | (1 << 63) }
}

impl Spill {
    /// An empty sample whose runs go to `dir/{id}-RRRR.f64` (the folder is created at
    /// the first run; `id` must be unique among the samples sharing `dir`).
    pub fn new(dir: Arc<Path>, id: u64, cap: usize) -> Self {
        Self {
            dir,
            id,
            cap: cap.max(1),
            buf: Vec::new(),
            runs: Vec::new(),
            n: 0,
        }
    }

    /// Finite values held (non-finite ones are ignored, as `describe` ignores them).
    pub fn len(&self) -> usize {
        self.n
    }

    /// No finite value yet.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Sorted runs written so far.
    pub fn runs(&self) -> usize {
        self.runs.len()
    }

    /// Adds `x` if it is finite.
    pub fn push(&mut self, x: f64) -> Result<(), StudyError> {
        if !x.is_finite() {
            return Ok(());
        }
        self.buf.push(x);
        self.n += 1;
        if self.buf.len() >= self.cap {
            self.write_run()?;
        }
        Ok(())
    }

    fn write_run(&mut self) -> Result<(), StudyError> {
        self.buf.sort_by(f64::total_cmp);
        std::fs::create_dir_all(&self.dir).map_err(StudyError::io(&*self.dir))?;
        let path = self
            .dir
            .join(format!("{:012}-{:04}.f64", self.id, self.runs.len()));
        let file = File::create(&path).map_err(StudyError::io(&path))?;
        // Registered before the write, so a failed run's file is removed too.
        self.runs.push(path.clone());
        let mut w = BufWriter::with_capacity(READ_BUFFER, file);
        let io = |e| StudyError::io(&path)(e);
        for x in &self.buf {
            w.write_all(&x.to_le_bytes()).map_err(io)?;
        }
        w.flush().map_err(io)?;
        self.buf.clear();
        Ok(())
    }

    /// The statistics of the values ([`crate::stats::describe`]'s, bit for bit) and
    /// their type-7 quantiles at `extra`.
    pub fn describe(&mut self, extra: &[f64]) -> Result<(Describe, Vec<f64>), StudyError> {
        self.buf.sort_by(f64::total_cmp);
        if self.runs.is_empty() {
            let v = &self.buf;
            return Ok(describe_sorted(v.len(), || v.iter().copied(), extra));
        }
        let error: RefCell<Option<StudyError>> = RefCell::new(None);
        let out = describe_sorted(self.n, || Merge::new(&self.runs, &self.buf, &error), extra);
        match error.into_inner() {
            Some(e) => Err(e),
            None => Ok(out),
        }
    }
}

impl Drop for Spill {
    fn drop(&mut self) {
        for r in &self.runs {
            let _ = std::fs::remove_file(r);
        }
    }
}

/// One sorted run being read.
struct Run<'a> {
    path: &'a Path,
    reader: BufReader<File>,
}

impl Run<'_> {
    fn next(&mut self) -> Result<Option<f64>, StudyError> {
        let mut b = [0u8; 8];
        match self.reader.read_exact(&mut b) {
            Ok(()) => Ok(Some(f64::from_le_bytes(b))),
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => Ok(None),
            Err(e) => Err(StudyError::io(self.path)(e)),
        }
    }
}

/// The k-way merge of the runs and the sorted buffer, ascending by
/// [`f64::total_cmp`]. Equal keys are equal bits, so which source gives a tie first
/// does not change the sequence. A read error ends the stream early and is handed to
/// `err` (the caller then discards the figures).
struct Merge<'a> {
    runs: Vec<Run<'a>>,
    buf: &'a [f64],
    at: usize,
    heap: BinaryHeap<Reverse<(u64, usize)>>,
    err: &'a RefCell<Option<StudyError>>,
}

impl<'a> Merge<'a> {
    fn fail(&mut self, e: StudyError) {
        self.err.borrow_mut().get_or_insert(e);
        self.heap.clear();
        self.runs.clear();
        self.buf = &[];
    }

    fn new(paths: &'a [PathBuf], buf: &'a [f64], err: &'a RefCell<Option<StudyError>>) -> Self {
        let mut m = Self {
            runs: Vec::with_capacity(paths.len()),
            buf,
            at: 0,
            heap: BinaryHeap::with_capacity(paths.len() + 1),
            err,
        };
        for path in paths {
            match File::open(path) {
                Ok(f) => m.runs.push(Run {
                    path,
                    reader: BufReader::with_capacity(READ_BUFFER, f),
                }),
                Err(e) => {
                    m.fail(StudyError::io(path)(e));
                    return m;
                }
            }
        }
        for i in 0..m.runs.len() {
            m.refill(i);
        }
        if let Some(&x) = m.buf.first() {
            m.heap.push(Reverse((key(x), usize::MAX)));
        }
        m
    }

    fn refill(&mut self, i: usize) {
        match self.runs[i].next() {
            Ok(Some(x)) => self.heap.push(Reverse((key(x), i))),
            Ok(None) => {}
            Err(e) => self.fail(e),
        }
    }
}

impl Iterator for Merge<'_> {
    type Item = f64;

    fn next(&mut self) -> Option<f64> {
        let Reverse((k, i)) = self.heap.pop()?;
        if i == usize::MAX {
            self.at += 1;
            if let Some(&x) = self.buf.get(self.at) {
                self.heap.push(Reverse((key(x), usize::MAX)));
            }
        } else {
            self.refill(i);
        }
        let b = if k >> 63 == 1 { k & !(1 << 63) } else { !k };
        Some(f64::from_bits(b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::describe;
    use proptest::prelude::*;

    fn bits(d: &Describe) -> Vec<Option<u64>> {
        [
            d.mean, d.std, d.min, d.p05, d.p50, d.p95, d.max, d.ci95_lo, d.ci95_hi,
        ]
        .iter()
        .map(|x| x.map(f64::to_bits))
        .collect()
    }

    fn spilled(values: &[f64], cap: usize, extra: &[f64]) -> (Describe, Vec<f64>, usize) {
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("rollsweep-spill-{}-{k}", std::process::id()));
        let mut s = Spill::new(Arc::from(dir.as_path()), 7, cap);
        for &x in values {
            s.push(x).unwrap();
        }
        let runs = s.runs();
        let (d, q) = s.describe(extra).unwrap();
        drop(s);
        assert_eq!(std::fs::read_dir(&dir).map_or(0, |d| d.count()), 0);
        let _ = std::fs::remove_dir(&dir);
        (d, q, runs)
    }

    #[test]
    fn key_orders_as_total_cmp() {
        let v = [
            f64::NEG_INFINITY,
            -1.5,
            -0.0,
            0.0,
            f64::MIN_POSITIVE,
            2.0,
            f64::INFINITY,
        ];
        for w in v.windows(2) {
            assert!(key(w[0]) < key(w[1]), "{w:?}");
        }
    }

    #[test]
    fn a_spilled_cell_equals_describe_bit_for_bit() {
        // Ties, both zeros, non-finite values and more runs than one.
        let mut v: Vec<f64> = (0..1000)
            .map(|i| ((i * 37) % 101) as f64 * 0.1 - 3.0)
            .collect();
        v.extend([
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            0.0,
            1e300,
            -1e-300,
        ]);
        let (d, q, runs) = spilled(&v, 64, &[0.01, 0.99]);
        assert!(runs > 10);
        let want = describe(&v);
        assert_eq!(bits(&d), bits(&want));
        assert_eq!(d.n, want.n);
        let mut sorted: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        sorted.sort_by(f64::total_cmp);
        let e = [0.01, 0.99].map(|p| crate::stats::quantile_sorted(&sorted, p).to_bits());
        assert_eq!(q.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), e);
        // No finite value at all: describe's default.
        let (d, q, _) = spilled(&[f64::NAN, f64::INFINITY], 1, &[0.5]);
        assert_eq!((d, q), (Describe::default(), Vec::new()));
    }

    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![
            6 => (-50i32..50).prop_map(|i| f64::from(i) * 0.25),
            3 => proptest::num::f64::NORMAL | proptest::num::f64::ZERO | proptest::num::f64::SUBNORMAL,
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => Just(f64::NEG_INFINITY),
        ]
    }

    proptest! {
        #[test]
        fn spill_path_equals_in_memory_path(
            v in proptest::collection::vec(value(), 0..400),
            cap in 1usize..50,
        ) {
            let (d, q, _) = spilled(&v, cap, &[0.01, 0.99]);
            let want = describe(&v);
            prop_assert_eq!(d.n, want.n);
            prop_assert_eq!(bits(&d), bits(&want));
            let (m, mq, _) = spilled(&v, usize::MAX, &[0.01, 0.99]);
            prop_assert_eq!(bits(&m), bits(&want));
            prop_assert_eq!(
                q.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                mq.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
        }
    }
}
