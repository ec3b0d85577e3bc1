//! The output folder of a study: the one owner of its layout, and the one reader of a
//! finished study.
//!
//! ```text
//! DIR/study.lock.json                       study id, the study as TOML, shard, tool version, model fingerprint
//! DIR/.run.lock                             held (OS advisory lock) by the one run writing the folder
//! DIR/chunks/chunk-00000042.parquet         one chunk of jobs (removed once the outputs are written)
//! DIR/chunks/chunk-00000042.json            its record: study, chunk, job range, size, SHA-256
//! DIR/traces/cell-00003-rep-00000.parquet   kept traces ([keep] traces = k)
//! DIR/jobs.parquet                          one row per job, in job order
//! DIR/cells.parquet                         one row per cell: counts, statistics, risk figures
//! DIR/study.json                            the manifest: ids, counts, SHA-256 of the outputs
//! DIR/report.md, DIR/plots/                 written by `rollsweep report`
//! ```
//! (A cluster study folder holds such folders as `shard-K/` and `merged/`; its own
//! layout is `rollsweep-cluster`'s.)
//!
//! Every path above is built here and nowhere else; [`Lock::plan`] is the one way from
//! a lock file back to its [`Plan`], and [`FinishedStudy::open`] the one way to open a
//! finished folder for reading.

use std::path::{Path, PathBuf};

use arrow_array::RecordBatch;
use serde::{Deserialize, Serialize};

use crate::StudyError;
use crate::plan::Plan;
use crate::plan::Shard;
use crate::spec::StudyFile;
use crate::table::read_parquet;

/// The files and folders of one study output folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    dir: PathBuf,
}

impl Layout {
    /// Lock file name.
    pub const LOCK: &'static str = "study.lock.json";
    /// Manifest file name.
    pub const MANIFEST: &'static str = "study.json";
    /// Per-job results file name.
    pub const JOBS: &'static str = "jobs.parquet";
    /// Per-cell results file name.
    pub const CELLS: &'static str = "cells.parquet";
    /// Report file name.
    pub const REPORT: &'static str = "report.md";
    /// The file a run holds an exclusive OS lock on while it writes the folder.
    pub const RUN_LOCK: &'static str = ".run.lock";

    /// The layout of the folder `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    /// The folder itself.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// `DIR/study.lock.json`.
    pub fn lock(&self) -> PathBuf {
        self.dir.join(Self::LOCK)
    }

    /// `DIR/chunks`.
    pub fn chunks_dir(&self) -> PathBuf {
        self.dir.join("chunks")
    }

    /// `DIR/chunks/chunk-KKKKKKKK.parquet`.
    pub fn chunk(&self, k: u64) -> PathBuf {
        self.chunks_dir().join(format!("chunk-{k:08}.parquet"))
    }

    /// `DIR/chunks/chunk-KKKKKKKK.json`: the record of chunk k ([`ChunkRecord`]).
    pub fn chunk_record(&self, k: u64) -> PathBuf {
        self.chunks_dir().join(format!("chunk-{k:08}.json"))
    }

    /// `DIR/.reduce-spill`: the reducer's sorted runs of cells too large for memory
    /// ([`crate::spill`]), removed when the outputs are written.
    pub fn reduce_spill_dir(&self) -> PathBuf {
        self.dir.join(".reduce-spill")
    }

    /// `DIR/.run.lock`.
    pub fn run_lock(&self) -> PathBuf {
        self.dir.join(Self::RUN_LOCK)
    }

    /// The chunk index of a file name in `chunks/` (`chunk-00000042.parquet` -> 42).
    pub fn chunk_index(file_name: &str) -> Option<u64> {
        file_name
            .strip_prefix("chunk-")
            .and_then(|n| n.strip_suffix(".parquet"))
            .and_then(|n| n.parse().ok())
    }

    /// `DIR/traces`.
    pub fn traces_dir(&self) -> PathBuf {
        self.dir.join("traces")
    }

    /// `DIR/traces/cell-CCCCC-rep-RRRRR.parquet`.
    pub fn trace(&self, cell: usize, replicate: u64) -> PathBuf {
        self.traces_dir().join(Self::trace_name(cell, replicate))
    }

    /// File name of a kept trace.
    pub fn trace_name(cell: usize, replicate: u64) -> String {
        format!("cell-{cell:05}-rep-{replicate:05}.parquet")
    }

    /// `DIR/jobs.parquet`.
    pub fn jobs(&self) -> PathBuf {
        self.dir.join(Self::JOBS)
    }

    /// `DIR/cells.parquet`.
    pub fn cells(&self) -> PathBuf {
        self.dir.join(Self::CELLS)
    }

    /// `DIR/study.json`.
    pub fn manifest(&self) -> PathBuf {
        self.dir.join(Self::MANIFEST)
    }

    /// `DIR/report.md`.
    pub fn report(&self) -> PathBuf {
        self.dir.join(Self::REPORT)
    }

    /// `DIR/plots`.
    pub fn plots_dir(&self) -> PathBuf {
        self.dir.join("plots")
    }

    /// True once the final outputs are written (the manifest is written last).
    pub fn is_finished(&self) -> bool {
        self.manifest().is_file()
    }

    /// Reads the lock, if the folder has one.
    pub fn read_lock(&self) -> Result<Option<Lock>, StudyError> {
        let path = self.lock();
        if !path.exists() {
            return Ok(None);
        }
        let text = crate::input::read_text(&path)?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|source| StudyError::Json { path, source })
    }

    /// Takes the folder's exclusive run lock (an OS advisory lock on `DIR/.run.lock`,
    /// released when the guard drops or the process dies, even by kill -9). Refuses
    /// when another process holds it.
    pub fn lock_for_writing(&self) -> Result<RunGuard, StudyError> {
        let path = self.run_lock();
        no_link(&path)?;
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(StudyError::io(&path))?;
        match file.try_lock() {
            Ok(()) => Ok(RunGuard { _file: file }),
            Err(std::fs::TryLockError::WouldBlock) => Err(StudyError::Invalid {
                origin: self.dir.display().to_string(),
                key: "--out".into(),
                value: self.dir.display().to_string(),
                reason: "another rollsweep run is writing this folder; wait for it to finish (or stop it) and resume then".into(),
            }),
            Err(std::fs::TryLockError::Error(e)) => Err(StudyError::Io { path, source: e }),
        }
    }

    /// Checks chunk `k` of `plan` against its record: the record exists and names this
    /// study, this chunk and its job range, and the file has the recorded size and
    /// SHA-256. `Err` says what is wrong.
    pub fn verify_chunk(&self, plan: &Plan, k: u64) -> Result<(), String> {
        let record_path = self.chunk_record(k);
        let text = crate::input::read_text(&record_path)
            .map_err(|e| format!("its record cannot be read: {e}"))?;
        let r: ChunkRecord = serde_json::from_str(&text)
            .map_err(|e| format!("its record {} is damaged: {e}", record_path.display()))?;
        let jobs = plan.chunk_jobs(k);
        let expected = ChunkRecord::of(plan, k, r.bytes, r.sha256.clone());
        let hex = |s: &str| s.len() == 64 && s.bytes().all(|b| b.is_ascii_hexdigit());
        if !hex(&r.sha256) {
            return Err(format!(
                "its record {} is damaged: sha256 is not 64 hex digits",
                record_path.display()
            ));
        }
        if r != expected {
            return Err(format!(
                "its record is of another chunk (study {}, chunk {}, jobs {}..{}; expected study {}, chunk {k}, jobs {}..{})",
                r.study_id,
                r.chunk,
                r.first_job,
                r.first_job.saturating_add(r.jobs),
                plan.study_id,
                jobs.start,
                jobs.end
            ));
        }
        let path = self.chunk(k);
        let (bytes, sha256) = file_sha256(&path).map_err(|e| format!("cannot be read: {e}"))?;
        if bytes != r.bytes || sha256 != r.sha256 {
            return Err(format!(
                "its bytes do not match its record ({bytes} bytes, SHA-256 {}...; recorded {} bytes, {}...): damaged or replaced",
                &sha256[..12],
                r.bytes,
                &r.sha256[..12]
            ));
        }
        Ok(())
    }

    /// Writes the record of chunk `k` of `plan`, whose file has just been written.
    pub fn write_chunk_record(&self, plan: &Plan, k: u64) -> Result<(), StudyError> {
        let path = self.chunk(k);
        let (bytes, sha256) = file_sha256(&path).map_err(StudyError::io(&path))?;
        let record = ChunkRecord::of(plan, k, bytes, sha256);
        let record_path = self.chunk_record(k);
        let text = serde_json::to_string_pretty(&record).map_err(|source| StudyError::Json {
            path: record_path.clone(),
            source,
        })?;
        crate::table::atomic_write_bytes(&record_path, text.as_bytes())
    }
}

/// Refuses `path` when it is a symbolic link (or anything but a file or folder): a link
/// planted in an output folder must not carry a write outside it.
pub fn no_link(path: &Path) -> Result<(), StudyError> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() || !(m.is_file() || m.is_dir()) => {
            Err(StudyError::Invalid {
                origin: path.display().to_string(),
                key: "--out".into(),
                value: path.display().to_string(),
                reason: "is a link or a special file, not a plain file or folder; rollsweep does not write through it".into(),
            })
        }
        _ => Ok(()),
    }
}

/// Held while a run writes a folder ([`Layout::lock_for_writing`]).
#[derive(Debug)]
pub struct RunGuard {
    _file: std::fs::File,
}

/// The record of one chunk file, written beside it once it is complete: what resume,
/// merge and the reducer check before they trust the chunk.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChunkRecord {
    /// The study it belongs to.
    pub study_id: String,
    /// Its chunk index.
    pub chunk: u64,
    /// Its first job.
    pub first_job: u64,
    /// Its number of jobs.
    pub jobs: u64,
    /// Size of the file in bytes.
    pub bytes: u64,
    /// SHA-256 of the file (hex).
    pub sha256: String,
}

impl ChunkRecord {
    /// The record chunk `k` of `plan` must have, for a file of `bytes` with `sha256`.
    fn of(plan: &Plan, k: u64, bytes: u64, sha256: String) -> Self {
        let jobs = plan.chunk_jobs(k);
        Self {
            study_id: plan.study_id.clone(),
            chunk: k,
            first_job: jobs.start,
            jobs: jobs.end - jobs.start,
            bytes,
            sha256,
        }
    }
}

/// Size and SHA-256 (hex) of a file, streamed.
pub fn file_sha256(path: &Path) -> std::io::Result<(u64, String)> {
    use sha2::{Digest, Sha256};
    let mut file = std::fs::File::open(path)?;
    let mut hasher = Sha256::new();
    let bytes = std::io::copy(&mut file, &mut hasher)?;
    let hex = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    Ok((bytes, hex))
}

/// The lock file that ties an output folder to one study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lock {
    /// Study id (hash of the resolved study).
    pub study_id: String,
    /// The resolved study as TOML (replicates override applied).
    pub study_toml: String,
    /// Where the study came from.
    pub origin: String,
    /// The shard this folder holds, if any.
    pub shard: Option<Shard>,
    /// Version of the rollsweep that wrote the folder (empty: written before 0.1.0
    /// recorded it).
    #[serde(default)]
    pub tool_version: String,
    /// The model fingerprint of that build ([`crate::scenario::model_fingerprint`]).
    #[serde(default)]
    pub model_fingerprint: String,
    /// The seed -> road mapping of that build
    /// ([`rollsweep_road::ROAD_GENERATOR_VERSION`]; 0: written before it was recorded).
    #[serde(default)]
    pub road_generator_version: u32,
}

impl Lock {
    /// The lock of a folder about to run `plan` (or shard `shard` of it).
    pub fn of(plan: &Plan, shard: Option<Shard>) -> Result<Self, StudyError> {
        Ok(Self {
            study_id: plan.study_id.clone(),
            study_toml: toml::to_string(&plan.study)?,
            origin: plan.origin.clone(),
            shard,
            tool_version: TOOL_VERSION.into(),
            model_fingerprint: crate::scenario::model_fingerprint().into(),
            road_generator_version: rollsweep_road::ROAD_GENERATOR_VERSION,
        })
    }

    /// Refuses to add to a folder written by another build (another version, a model
    /// whose numbers differ, or another seed -> road mapping): its results and this
    /// build's must not be mixed.
    pub fn check_same_build(&self, dir: &Path) -> Result<(), StudyError> {
        let here = crate::scenario::model_fingerprint();
        let roads = rollsweep_road::ROAD_GENERATOR_VERSION;
        if self.tool_version == TOOL_VERSION
            && self.model_fingerprint == here
            && self.road_generator_version == roads
        {
            return Ok(());
        }
        let written = if self.tool_version.is_empty() {
            "an earlier rollsweep that recorded no version".to_string()
        } else {
            format!(
                "rollsweep {} (model fingerprint {}, road generator version {})",
                self.tool_version, self.model_fingerprint, self.road_generator_version
            )
        };
        Err(StudyError::Invalid {
            origin: dir.display().to_string(),
            key: "--out".into(),
            value: dir.display().to_string(),
            reason: format!(
                "was written by {written}, this is rollsweep {TOOL_VERSION} (model fingerprint {here}, road generator version {roads}): results of two builds must not be mixed; run into a new folder, or delete this one"
            ),
        })
    }

    /// The study the lock holds, as parsed and checked.
    pub fn study(&self) -> Result<StudyFile, StudyError> {
        StudyFile::from_toml(&self.study_toml, &self.origin)
    }

    /// The plan of the study the lock holds, rebuilt (no `--replicates` override: the
    /// lock's study has it applied already).
    pub fn plan(&self) -> Result<Plan, StudyError> {
        Plan::new(self.study()?, &self.origin, None)
    }
}

/// The version recorded in locks and manifests.
pub const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");

/// A finished study folder, opened for reading (by `report`, `regress`, `status`).
#[derive(Debug)]
pub struct FinishedStudy {
    /// Where it is.
    pub layout: Layout,
    /// Its lock.
    pub lock: Lock,
}

impl FinishedStudy {
    /// Opens `dir`: it must hold a lock and the final outputs.
    pub fn open(dir: &Path) -> Result<Self, StudyError> {
        let layout = Layout::new(dir);
        let not_study = |reason: String| StudyError::Invalid {
            origin: dir.display().to_string(),
            key: "DIR".into(),
            value: dir.display().to_string(),
            reason,
        };
        let lock = layout.read_lock()?.ok_or_else(|| {
            not_study(format!(
                "has no {}: not a rollsweep output folder",
                Layout::LOCK
            ))
        })?;
        for (file, path) in [
            (Layout::JOBS, layout.jobs()),
            (Layout::MANIFEST, layout.manifest()),
        ] {
            if !path.is_file() {
                return Err(not_study(format!(
                    "has no {file}: the study has not finished (or is a shard; merge first)"
                )));
            }
        }
        Ok(Self { layout, lock })
    }

    /// The manifest (`study.json`) as a JSON tree.
    pub fn manifest(&self) -> Result<serde_json::Value, StudyError> {
        let path = self.layout.manifest();
        let text = crate::input::read_text(&path)?;
        serde_json::from_str(&text).map_err(|source| StudyError::Json { path, source })
    }

    /// The batches of `jobs.parquet`.
    pub fn jobs(&self) -> Result<Vec<RecordBatch>, StudyError> {
        read_parquet(&self.layout.jobs())
    }

    /// The batches of `cells.parquet`.
    pub fn cells(&self) -> Result<Vec<RecordBatch>, StudyError> {
        read_parquet(&self.layout.cells())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)] // tests: a panic is the failure report
    use super::*;

    #[test]
    fn chunk_names_round_trip() {
        let l = Layout::new("/out");
        let p = l.chunk(42);
        assert_eq!(p, Path::new("/out/chunks/chunk-00000042.parquet"));
        let name = p.file_name().unwrap().to_str().unwrap();
        assert_eq!(Layout::chunk_index(name), Some(42));
        assert_eq!(Layout::chunk_index("chunk-42.parquet.tmp"), None);
        assert_eq!(Layout::chunk_index("notes.txt"), None);
        assert_eq!(
            l.trace(3, 0),
            Path::new("/out/traces/cell-00003-rep-00000.parquet")
        );
    }

    #[test]
    fn a_folder_opens_only_when_finished() {
        let dir = std::env::temp_dir().join(format!("rollsweep-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let why = |d: &Path| FinishedStudy::open(d).unwrap_err().to_string();
        assert!(
            why(&dir).contains("has no study.lock.json"),
            "{}",
            why(&dir)
        );
        let study = StudyFile::from_toml("name = \"s\"", "s.toml").unwrap();
        let plan = Plan::new(study, "s.toml", None).unwrap();
        let lock = serde_json::to_string(&Lock::of(&plan, None).unwrap()).unwrap();
        std::fs::write(Layout::new(&dir).lock(), lock).unwrap();
        assert!(why(&dir).contains("has no jobs.parquet"), "{}", why(&dir));
        std::fs::write(Layout::new(&dir).jobs(), b"").unwrap();
        assert!(why(&dir).contains("has no study.json"), "{}", why(&dir));
        std::fs::write(Layout::new(&dir).manifest(), b"{}").unwrap();
        let f = FinishedStudy::open(&dir).unwrap();
        assert_eq!(f.lock.plan().unwrap().study_id, plan.study_id);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
