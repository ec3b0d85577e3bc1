//! Column tables written atomically as Parquet (Zstd) or CSV.
//!
//! A file is written to `NAME.tmp` beside its destination, synced, then renamed, so a
//! crash never leaves a truncated file under the final name.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{
    ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;

use crate::StudyError;

/// One column's values. `None` is a null.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// 64-bit floats.
    F64(Vec<Option<f64>>),
    /// Signed integers.
    I64(Vec<Option<i64>>),
    /// Unsigned integers (seeds).
    U64(Vec<Option<u64>>),
    /// Booleans.
    Bool(Vec<Option<bool>>),
    /// UTF-8 strings.
    Str(Vec<Option<String>>),
}

impl Values {
    /// Number of rows.
    pub fn len(&self) -> usize {
        match self {
            Self::F64(v) => v.len(),
            Self::I64(v) => v.len(),
            Self::U64(v) => v.len(),
            Self::Bool(v) => v.len(),
            Self::Str(v) => v.len(),
        }
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn data_type(&self) -> DataType {
        match self {
            Self::F64(_) => DataType::Float64,
            Self::I64(_) => DataType::Int64,
            Self::U64(_) => DataType::UInt64,
            Self::Bool(_) => DataType::Boolean,
            Self::Str(_) => DataType::Utf8,
        }
    }

    fn to_arrow(&self) -> ArrayRef {
        match self {
            Self::F64(v) => Arc::new(Float64Array::from(v.clone())),
            Self::I64(v) => Arc::new(Int64Array::from(v.clone())),
            Self::U64(v) => Arc::new(UInt64Array::from(v.clone())),
            Self::Bool(v) => Arc::new(BooleanArray::from(v.clone())),
            Self::Str(v) => Arc::new(StringArray::from(v.clone())),
        }
    }

    fn csv_cell(&self, row: usize) -> String {
        match self {
            Self::F64(v) => v[row].map(|x| format!("{x:?}")).unwrap_or_default(),
            Self::I64(v) => v[row].map(|x| x.to_string()).unwrap_or_default(),
            Self::U64(v) => v[row].map(|x| x.to_string()).unwrap_or_default(),
            Self::Bool(v) => v[row].map(|x| x.to_string()).unwrap_or_default(),
            Self::Str(v) => v[row].as_deref().map(csv_quote).unwrap_or_default(),
        }
    }
}

fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A table: named columns of equal length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// (name, values), in column order.
    pub columns: Vec<(String, Values)>,
}

impl Table {
    /// Appends a column.
    pub fn push(&mut self, name: impl Into<String>, values: Values) {
        self.columns.push((name.into(), values));
    }

    /// Appends a float column without nulls.
    pub fn push_f64(&mut self, name: impl Into<String>, values: Vec<f64>) {
        self.push(name, Values::F64(values.into_iter().map(Some).collect()));
    }

    /// Number of rows (0 for no columns).
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.1.len())
    }

    /// The Arrow schema.
    pub fn schema(&self) -> Arc<Schema> {
        Arc::new(Schema::new(
            self.columns
                .iter()
                .map(|(n, v)| Field::new(n, v.data_type(), true))
                .collect::<Vec<_>>(),
        ))
    }

    /// The table as one Arrow record batch.
    pub fn to_batch(&self) -> Result<RecordBatch, StudyError> {
        let arrays = self.columns.iter().map(|(_, v)| v.to_arrow()).collect();
        RecordBatch::try_new(self.schema(), arrays).map_err(|source| StudyError::Arrow {
            path: PathBuf::new(),
            source,
        })
    }

    /// Writes by extension: `.parquet` or `.csv` (else an input error, see
    /// [`check_table_path`]).
    pub fn write(&self, path: &Path) -> Result<(), StudyError> {
        check_table_path(path, "output file")?;
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => self.write_csv(path),
            _ => self.write_parquet(path),
        }
    }

    /// Writes Parquet, atomically.
    pub fn write_parquet(&self, path: &Path) -> Result<(), StudyError> {
        atomic_write(path, |file| {
            let mut writer = parquet_writer(file, self.schema(), path)?;
            writer
                .write(&self.to_batch()?)
                .map_err(StudyError::parquet(path))?;
            writer.close().map_err(StudyError::parquet(path))?;
            Ok(())
        })
    }

    /// Writes CSV (header row, floats in shortest round-trip form), atomically.
    pub fn write_csv(&self, path: &Path) -> Result<(), StudyError> {
        atomic_write(path, |file| {
            let mut w = BufWriter::new(file);
            let header: Vec<String> = self.columns.iter().map(|(n, _)| csv_quote(n)).collect();
            writeln!(w, "{}", header.join(",")).map_err(StudyError::io(path))?;
            for row in 0..self.rows() {
                let cells: Vec<String> =
                    self.columns.iter().map(|(_, v)| v.csv_cell(row)).collect();
                writeln!(w, "{}", cells.join(",")).map_err(StudyError::io(path))?;
            }
            w.flush().map_err(StudyError::io(path))?;
            Ok(())
        })
    }
}

/// Checks that `path` (given as `flag`) names a table file [`Table::write`] can write:
/// `.parquet` or `.csv`, in a folder that exists. Callers check before the work that
/// fills the table, so a typo costs no run.
pub fn check_table_path(path: &Path, flag: &str) -> Result<(), StudyError> {
    let bad = |reason: &str| StudyError::Parse {
        origin: format!("{flag} {}", path.display()),
        message: reason.into(),
    };
    if !matches!(
        path.extension().and_then(|e| e.to_str()),
        Some("parquet" | "csv")
    ) {
        return Err(bad("the file name must end in .parquet or .csv"));
    }
    if path.is_dir() || path.to_string_lossy().ends_with(std::path::MAIN_SEPARATOR) {
        return Err(bad("is a folder; give a file name"));
    }
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => {
            Err(bad("its folder does not exist"))
        }
        _ => Ok(()),
    }
}

/// A Parquet writer with the project's settings: Zstd level 3, no created-by version
/// string variation (parquet-rs writes its own fixed one), statistics on. `path` names
/// the file in errors.
pub fn parquet_writer(
    file: File,
    schema: Arc<Schema>,
    path: &Path,
) -> Result<ArrowWriter<File>, StudyError> {
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(3).map_err(StudyError::parquet(path))?,
        ))
        .build();
    ArrowWriter::try_new(file, schema, Some(props)).map_err(StudyError::parquet(path))
}

/// The temporary path used while `path` is being written.
pub fn temp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Writes through `body` into a temporary file, syncs it and renames it to `path`.
pub fn atomic_write<F>(path: &Path, body: F) -> Result<(), StudyError>
where
    F: FnOnce(File) -> Result<(), StudyError>,
{
    let tmp = temp_path(path);
    // A stale temporary (a killed run) is removed first; then the file is created
    // exclusively (O_EXCL), which refuses to follow a link planted at its name, so a
    // write never lands outside the folder.
    match std::fs::remove_file(&tmp) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(StudyError::Io {
                path: tmp,
                source: e,
            });
        }
        _ => {}
    }
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(StudyError::io(&tmp))?;
    let written = file
        .try_clone()
        .map_err(StudyError::io(&tmp))
        .and_then(body)
        .and_then(|()| file.sync_all().map_err(StudyError::io(&tmp)))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(StudyError::io(path)));
    if written.is_err() {
        // Leave no half-written temporary beside the results.
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Writes bytes atomically.
pub fn atomic_write_bytes(path: &Path, bytes: &[u8]) -> Result<(), StudyError> {
    atomic_write(path, |mut f| {
        f.write_all(bytes).map_err(StudyError::io(path))
    })
}

/// Reads every record batch of a Parquet file.
pub fn read_parquet(path: &Path) -> Result<Vec<RecordBatch>, StudyError> {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let file = File::open(path).map_err(StudyError::io(path))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(StudyError::parquet(path))?
        .build()
        .map_err(StudyError::parquet(path))?;
    reader
        .collect::<Result<Vec<_>, _>>()
        .map_err(|source| StudyError::Arrow {
            path: path.to_path_buf(),
            source,
        })
}

/// Typed column access on a record batch.
pub trait BatchExt {
    /// A float column.
    fn f64_col(&self, name: &str) -> Result<Vec<Option<f64>>, StudyError>;
    /// An unsigned column.
    fn u64_col(&self, name: &str) -> Result<Vec<u64>, StudyError>;
    /// A string column.
    fn str_col(&self, name: &str) -> Result<Vec<Option<String>>, StudyError>;
    /// A boolean column.
    fn bool_col(&self, name: &str) -> Result<Vec<Option<bool>>, StudyError>;
}

fn column<'a, T: 'static>(b: &'a RecordBatch, name: &str) -> Result<&'a T, StudyError> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| {
            StudyError::corrupt(
                PathBuf::new(),
                format!("column `{name}` missing or of the wrong type"),
            )
        })
}

impl BatchExt for RecordBatch {
    fn f64_col(&self, name: &str) -> Result<Vec<Option<f64>>, StudyError> {
        Ok(column::<Float64Array>(self, name)?.iter().collect())
    }
    fn u64_col(&self, name: &str) -> Result<Vec<u64>, StudyError> {
        Ok(column::<UInt64Array>(self, name)?
            .iter()
            .map(|v| v.unwrap_or(0))
            .collect())
    }
    fn str_col(&self, name: &str) -> Result<Vec<Option<String>>, StudyError> {
        Ok(column::<StringArray>(self, name)?
            .iter()
            .map(|v| v.map(str::to_string))
            .collect())
    }
    fn bool_col(&self, name: &str) -> Result<Vec<Option<bool>>, StudyError> {
        Ok(column::<BooleanArray>(self, name)?.iter().collect())
    }
}
