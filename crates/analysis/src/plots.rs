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
        rollsweep_study::store::no_link(dir)?;
        std::fs::create_dir_all(dir).map_err(StudyError::io(dir))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            link_prefix: link_prefix.into(),
        })
    }

    /// Writes `svg` as `file` (made a safe file name first, see [`safe_file_name`]),
    /// atomically and without following a link planted at its name, and returns the
    /// link to it.
    pub fn write(&self, file: &str, svg: &str) -> Result<String, StudyError> {
        let file = safe_file_name(file);
        let path = self.dir.join(&file);
        rollsweep_study::table::atomic_write_bytes(&path, svg.as_bytes())?;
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

/// `file` as a name that stays in its folder: ASCII letters, digits, `.`, `_` and `-`
/// only (anything else, `/` and `\` included, becomes `-`), no leading dot (so neither
/// `..` nor a hidden file), never empty. Plot names are built from study names, labels
/// and values, which users write.
pub fn safe_file_name(file: &str) -> String {
    let mapped: String = file
        .chars()
        .map(|c| match c {
            'a'..='z' | 'A'..='Z' | '0'..='9' | '.' | '_' | '-' => c,
            _ => '-',
        })
        .collect();
    let trimmed = mapped.trim_start_matches('.');
    if trimmed.is_empty() {
        "plot".into()
    } else {
        trimmed.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names_stay_in_their_folder() {
        for (given, safe) in [
            ("../../x.svg", "-..-x.svg"),
            ("/etc/passwd", "-etc-passwd"),
            ("a\\b.svg", "a-b.svg"),
            ("..", "plot"),
            ("table6-coh2-class-c.svg", "table6-coh2-class-c.svg"),
            ("name\n# heading.svg", "name---heading.svg"),
        ] {
            assert_eq!(safe_file_name(given), safe, "{given}");
            assert!(!safe.contains('/') && !safe.starts_with('.'));
        }
    }
}
