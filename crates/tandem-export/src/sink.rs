//! The two file formats: a CSV writer (one row at a time, no row kept) and a Parquet writer
//! (columns built in Arrow arrays of [`BATCH_ROWS`] rows, each batch written as one row
//! group, so memory does not grow with the recording).

use crate::ExportError;
use crate::table::{Cell, Column, ColumnType, TableSink};
use arrow::array::{ArrayRef, BooleanBuilder, Float64Builder, Int64Builder, StringBuilder};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Rows per Arrow record batch and per Parquet row group.
pub const BATCH_ROWS: usize = 65_536;

/// A table file being written.
pub(crate) trait FileSink: TableSink {
    /// Closes the file; `notes` (key, value) go into its metadata where the format has some.
    fn finish(self: Box<Self>, notes: &[(String, String)]) -> Result<(), ExportError>;
}

/// CSV: a header line, then one line per row; floats in their shortest round-trip form with
/// a decimal point (`1.0`, `0.25`; `.` whatever the locale, no thousands separator, no
/// exponent; `NaN`, `inf`), null as an empty field.
pub(crate) struct CsvSink {
    path: PathBuf,
    writer: csv::Writer<BufWriter<File>>,
    field: String,
}

impl CsvSink {
    /// Creates `path` and writes the header.
    pub(crate) fn create(path: &Path, columns: &[Column]) -> Result<CsvSink, ExportError> {
        let file = File::create(path).map_err(|source| ExportError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(BufWriter::new(file));
        writer
            .write_record(columns.iter().map(|c| c.name.as_str()))
            .map_err(|source| csv_error(path, source))?;
        Ok(CsvSink {
            path: path.to_path_buf(),
            writer,
            field: String::new(),
        })
    }
}

fn csv_error(path: &Path, source: csv::Error) -> ExportError {
    ExportError::Csv {
        path: path.to_path_buf(),
        source,
    }
}

impl TableSink for CsvSink {
    fn cell(&mut self, cell: Cell<'_>) -> Result<(), ExportError> {
        self.field.clear();
        let text = match cell {
            Cell::Float(None) => "",
            Cell::Float(Some(v)) => {
                let _ = write!(self.field, "{v}");
                // `1` would read back as an integer column: floats keep a decimal point.
                if v.is_finite() && !self.field.contains('.') {
                    self.field.push_str(".0");
                }
                &self.field
            }
            Cell::Int(v) | Cell::NullableInt(Some(v)) => {
                let _ = write!(self.field, "{v}");
                &self.field
            }
            Cell::NullableInt(None) | Cell::NullableBool(None) => "",
            Cell::NullableBool(Some(b)) => {
                if b {
                    "true"
                } else {
                    "false"
                }
            }
            Cell::Bool(b) => {
                if b {
                    "true"
                } else {
                    "false"
                }
            }
            Cell::Text(t) => t,
        };
        self.writer
            .write_field(text)
            .map_err(|source| csv_error(&self.path, source))
    }

    fn end_row(&mut self) -> Result<(), ExportError> {
        self.writer
            .write_record(None::<&[u8]>)
            .map_err(|source| csv_error(&self.path, source))
    }
}

impl FileSink for CsvSink {
    fn finish(self: Box<Self>, _: &[(String, String)]) -> Result<(), ExportError> {
        let path = self.path.clone();
        let inner = self.writer.into_inner().map_err(|e| ExportError::Io {
            path: path.clone(),
            source: std::io::Error::other(e.error().to_string()),
        })?;
        let file = inner.into_inner().map_err(|e| ExportError::Io {
            path: path.clone(),
            source: e.into_error(),
        })?;
        file.sync_all()
            .map_err(|source| ExportError::Io { path, source })
    }
}

/// One column's Arrow builder.
enum Builder {
    Float(Float64Builder),
    Int(Int64Builder),
    Bool(BooleanBuilder),
    Text(StringBuilder),
}

impl Builder {
    fn new(ty: ColumnType) -> Builder {
        match ty {
            ColumnType::Float => Builder::Float(Float64Builder::with_capacity(BATCH_ROWS)),
            ColumnType::Int | ColumnType::NullableInt => {
                Builder::Int(Int64Builder::with_capacity(BATCH_ROWS))
            }
            ColumnType::Bool | ColumnType::NullableBool => {
                Builder::Bool(BooleanBuilder::with_capacity(BATCH_ROWS))
            }
            ColumnType::Text => Builder::Text(StringBuilder::with_capacity(BATCH_ROWS, 0)),
        }
    }

    /// Appends a cell; false when its type is not the column's.
    fn append(&mut self, cell: Cell<'_>) -> bool {
        match (self, cell) {
            (Builder::Float(b), Cell::Float(v)) => b.append_option(v),
            (Builder::Int(b), Cell::Int(v)) => b.append_value(v),
            (Builder::Int(b), Cell::NullableInt(v)) => b.append_option(v),
            (Builder::Bool(b), Cell::Bool(v)) => b.append_value(v),
            (Builder::Bool(b), Cell::NullableBool(v)) => b.append_option(v),
            (Builder::Text(b), Cell::Text(v)) => b.append_value(v),
            _ => return false,
        }
        true
    }

    fn finish(&mut self) -> ArrayRef {
        match self {
            Builder::Float(b) => Arc::new(b.finish()),
            Builder::Int(b) => Arc::new(b.finish()),
            Builder::Bool(b) => Arc::new(b.finish()),
            Builder::Text(b) => Arc::new(b.finish()),
        }
    }
}

/// The Arrow type of a column (nullable: floats and the typed labels).
fn arrow_field(c: &Column) -> Field {
    match c.ty {
        ColumnType::Float => Field::new(&c.name, DataType::Float64, true),
        ColumnType::Int => Field::new(&c.name, DataType::Int64, false),
        ColumnType::NullableInt => Field::new(&c.name, DataType::Int64, true),
        ColumnType::Bool => Field::new(&c.name, DataType::Boolean, false),
        ColumnType::NullableBool => Field::new(&c.name, DataType::Boolean, true),
        ColumnType::Text => Field::new(&c.name, DataType::Utf8, false),
    }
}

/// Parquet through `parquet`'s `ArrowWriter`, zstd-compressed, one row group per batch.
pub(crate) struct ParquetSink {
    path: PathBuf,
    schema: SchemaRef,
    writer: ArrowWriter<File>,
    builders: Vec<Builder>,
    column: usize,
    rows: usize,
}

impl ParquetSink {
    /// Creates `path` for a table of these columns.
    pub(crate) fn create(path: &Path, columns: &[Column]) -> Result<ParquetSink, ExportError> {
        let file = File::create(path).map_err(|source| ExportError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let schema: SchemaRef = Arc::new(Schema::new(
            columns.iter().map(arrow_field).collect::<Vec<_>>(),
        ));
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::default()))
            .set_max_row_group_row_count(Some(BATCH_ROWS))
            .set_created_by(format!("tandem-export {}", env!("CARGO_PKG_VERSION")))
            .build();
        let writer = ArrowWriter::try_new(file, Arc::clone(&schema), Some(props))
            .map_err(|source| parquet_error(path, source))?;
        Ok(ParquetSink {
            path: path.to_path_buf(),
            schema,
            writer,
            builders: columns.iter().map(|c| Builder::new(c.ty)).collect(),
            column: 0,
            rows: 0,
        })
    }

    /// Writes the rows built so far as one record batch (one row group).
    fn flush(&mut self) -> Result<(), ExportError> {
        if self.rows == 0 {
            return Ok(());
        }
        let arrays: Vec<ArrayRef> = self.builders.iter_mut().map(Builder::finish).collect();
        let batch = RecordBatch::try_new(Arc::clone(&self.schema), arrays).map_err(|e| {
            ExportError::Internal {
                path: self.path.clone(),
                detail: format!("record batch: {e}"),
            }
        })?;
        self.rows = 0;
        self.writer
            .write(&batch)
            .and_then(|()| self.writer.flush())
            .map_err(|source| parquet_error(&self.path, source))
    }
}

fn parquet_error(path: &Path, source: parquet::errors::ParquetError) -> ExportError {
    ExportError::Parquet {
        path: path.to_path_buf(),
        source,
    }
}

impl TableSink for ParquetSink {
    fn cell(&mut self, cell: Cell<'_>) -> Result<(), ExportError> {
        let ok = self
            .builders
            .get_mut(self.column)
            .is_some_and(|b| b.append(cell));
        if !ok {
            return Err(ExportError::Internal {
                path: self.path.clone(),
                detail: format!("cell {} of a row does not fit the layout", self.column),
            });
        }
        self.column += 1;
        Ok(())
    }

    fn end_row(&mut self) -> Result<(), ExportError> {
        if self.column != self.builders.len() {
            return Err(ExportError::Internal {
                path: self.path.clone(),
                detail: format!(
                    "a row has {} cells, the layout {} columns",
                    self.column,
                    self.builders.len()
                ),
            });
        }
        self.column = 0;
        self.rows += 1;
        if self.rows >= BATCH_ROWS {
            self.flush()?;
        }
        Ok(())
    }
}

impl FileSink for ParquetSink {
    fn finish(mut self: Box<Self>, notes: &[(String, String)]) -> Result<(), ExportError> {
        self.flush()?;
        for (k, v) in notes {
            self.writer
                .append_key_value_metadata(KeyValue::new(k.clone(), v.clone()));
        }
        let path = self.path.clone();
        let file = self
            .writer
            .into_inner()
            .map_err(|source| parquet_error(&path, source))?;
        file.sync_all()
            .map_err(|source| ExportError::Io { path, source })
    }
}
