//! Where the report's SVG plots go, and how the Markdown links to them.

use std::path::{Path, PathBuf};

use rollsweep_study::StudyError;

/// The plots folder of a report and the prefix of its links (`plots/` for
/// `DIR/report.md`).
#[derive(Debug, Clone)]
pub struct Plots {
    dir: PathBuf,
    link_prefix: String,
}

impl Plots {
    /// Plots written into `dir`, linked as `{link_prefix}{file}`; creates `dir`.
    pub fn create(dir: &Path, link_prefix: &str) -> Result<Self, StudyError> {
        std::fs::create_dir_all(dir).map_err(StudyError::io(dir))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            link_prefix: link_prefix.into(),
        })
    }

    /// Writes `svg` as `file` and returns the link to it.
    pub fn write(&self, file: &str, svg: &str) -> Result<String, StudyError> {
        let path = self.dir.join(file);
        std::fs::write(&path, svg).map_err(StudyError::io(&path))?;
        Ok(format!("{}{file}", self.link_prefix))
    }
}

/// An axis label for a jobs.parquet figure: its words and unit from the model's figure
/// table (`minimum lateral force, tyre 4 (RR) [N]` for `min_fy4_n`); the name itself
/// when it is not a figure.
pub fn metric_label(name: &str) -> String {
    match rollsweep_model::figure(name) {
        Some(f) => format!("{} [{}]", f.doc, f.unit),
        None => name.to_string(),
    }
}
