//! `trace.parquet` (`tacit run --trace-format parquet|both`): the rows of `trace.csv` as a Parquet
//! file, for pandas, polars, DuckDB and Arrow.
//!
//! The columns are the CSV's, in its order, with its values: `Float64` for every float column
//! (an `f32` command is widened through its shortest decimal digits, the CSV's text, so that it reads
//! back as the same `f64` a CSV parser gives), `UInt32` for the status words (unit `bits`). Each
//! field carries its `unit` and `meaning` (trace.columns.json's) as Arrow field metadata, which
//! arrow-rs stores in the file's Arrow schema and pyarrow reads back; the file's key-value metadata
//! holds the scenario's name, the trace's kind, tacit's version and trace.columns.json whole.
//! Snappy-compressed, the floats byte-stream-split, in row groups of [`ROW_GROUP`] rows.

use crate::output::columns::{self, Cell, TraceKind};
use crate::output::stopping::Stopping;
use anyhow::{bail, Context, Result};
use arrow_array::{ArrayRef, Float64Array, RecordBatch, RecordBatchReader, UInt32Array};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The file's name in the output folder.
pub const FILE: &str = "trace.parquet";

/// Rows per row group (and per batch handed to the writer).
pub const ROW_GROUP: usize = 65_536;

/// The file key-value metadata's keys.
pub const KEY_SCENARIO: &str = "tacit.scenario";
pub const KEY_KIND: &str = "tacit.kind";
pub const KEY_VERSION: &str = "tacit.version";
pub const KEY_COLUMNS: &str = "tacit.columns";

/// The unit the status words have, which makes a column `UInt32`.
const BITS: &str = "bits";

/// A column's values not yet handed to the writer.
enum Pending {
    F64(Vec<f64>),
    U32(Vec<u32>),
}

/// An open `trace.parquet`.
pub struct ParquetTrace {
    writer: ArrowWriter<Stopping>,
    schema: SchemaRef,
    pending: Vec<Pending>,
    rows: usize,
    /// Scratch for one row's cells.
    pub row: Vec<Cell>,
}

/// The Arrow schema of a `kind` trace with `header`: each field typed by its unit, with its unit
/// and meaning as metadata.
pub fn schema(kind: TraceKind, header: &[String]) -> Result<Schema> {
    let fields = header
        .iter()
        .map(|n| {
            let c = columns::column(kind, n)
                .with_context(|| format!("trace column {n:?} of a {} trace has no unit", kind.name()))?;
            let ty = if c.unit == BITS { DataType::UInt32 } else { DataType::Float64 };
            let meta = HashMap::from([("unit".to_string(), c.unit.to_string()), ("meaning".to_string(), c.meaning)]);
            Ok(Field::new(n.as_str(), ty, false).with_metadata(meta))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Schema::new(fields))
}

impl ParquetTrace {
    /// Creates `dir/trace.parquet` for a run of the scenario `scenario`, a `kind` trace with
    /// `header`; notes the file in `files`.
    pub fn create(
        dir: &Path,
        files: &mut Vec<PathBuf>,
        (kind, header): (TraceKind, &[String]),
        scenario: &str,
    ) -> Result<ParquetTrace> {
        let schema = Arc::new(schema(kind, header)?);
        let sidecar = serde_json::to_string(&columns::sidecar(kind, header)?)?;
        let meta = [
            (KEY_SCENARIO, scenario.to_string()),
            (KEY_KIND, kind.name().to_string()),
            (KEY_VERSION, env!("CARGO_PKG_VERSION").to_string()),
            (KEY_COLUMNS, sidecar),
        ];
        let mut props = WriterProperties::builder();
        for f in schema.fields().iter().filter(|f| f.data_type() == &DataType::Float64) {
            // A float's bytes split into streams (its exponents together, …), which snappy can
            // shrink; the plain layout it barely can. Dictionaries suit the status words only.
            let path = ColumnPath::from(f.name().as_str());
            props = props
                .set_column_dictionary_enabled(path.clone(), false)
                .set_column_encoding(path, Encoding::BYTE_STREAM_SPLIT);
        }
        let props = props
            .set_compression(Compression::SNAPPY)
            .set_max_row_group_row_count(Some(ROW_GROUP))
            .set_created_by(format!("tacit {}", env!("CARGO_PKG_VERSION")))
            .set_key_value_metadata(Some(meta.map(|(k, v)| KeyValue::new(k.to_string(), v)).to_vec()))
            .build();
        let p = dir.join(FILE);
        let file = std::fs::File::create(&p).with_context(|| format!("cannot create {}", p.display()))?;
        files.push(p.clone());
        let writer = ArrowWriter::try_new(Stopping::new(file), schema.clone(), Some(props))
            .with_context(|| format!("cannot start {}", p.display()))?;
        let pending = schema
            .fields()
            .iter()
            .map(|f| match f.data_type() {
                DataType::UInt32 => Pending::U32(Vec::with_capacity(ROW_GROUP)),
                _ => Pending::F64(Vec::with_capacity(ROW_GROUP)),
            })
            .collect();
        Ok(ParquetTrace { writer, schema, pending, rows: 0, row: Vec::new() })
    }

    /// Adds the row in [`Self::row`]; every [`ROW_GROUP`] rows they go to the file.
    pub fn push_row(&mut self) -> Result<()> {
        if self.row.len() != self.pending.len() {
            bail!("a trace row of {} values for {} columns", self.row.len(), self.pending.len());
        }
        for (k, (p, c)) in self.pending.iter_mut().zip(&self.row).enumerate() {
            match (p, *c) {
                (Pending::F64(v), Cell::F64(x)) => v.push(x),
                (Pending::F64(v), Cell::F32(x)) => v.push(widen(x)),
                (Pending::U32(v), Cell::Word(x)) => v.push(x),
                (_, c) => {
                    let f = self.schema.field(k);
                    bail!("trace column {:?} is {}, but its value is {c:?}", f.name(), f.data_type())
                }
            }
        }
        self.rows += 1;
        if self.rows == ROW_GROUP {
            self.write_pending()?;
        }
        Ok(())
    }

    /// Hands the pending rows to the writer as one batch.
    fn write_pending(&mut self) -> Result<()> {
        if self.rows == 0 {
            return Ok(());
        }
        let arrays: Vec<ArrayRef> = self
            .pending
            .iter_mut()
            .map(|p| -> ArrayRef {
                match p {
                    Pending::F64(v) => Arc::new(Float64Array::from(std::mem::take(v))),
                    Pending::U32(v) => Arc::new(UInt32Array::from(std::mem::take(v))),
                }
            })
            .collect();
        let batch = RecordBatch::try_new(self.schema.clone(), arrays)?;
        self.rows = 0;
        self.writer.write(&batch)?;
        Ok(())
    }

    /// Writes what is pending and the footer, and closes the file.
    pub fn finish(mut self) -> Result<()> {
        self.write_pending()?;
        self.writer.into_inner()?;
        Ok(())
    }
}

/// `x` as the `f64` its shortest decimal digits (the CSV's text for it) stand for.
fn widen(x: f32) -> f64 {
    if !x.is_finite() {
        return x as f64;
    }
    let mut b = ryu::Buffer::new();
    // ryu's digits of a finite value always parse.
    b.format_finite(x).parse().unwrap_or(x as f64)
}

/// A Parquet trace read back: its column names and values as `f64` (the status words are
/// integers below 2²⁴, exact in `f64`), in the file's order. What `tacit.run` reads a
/// Parquet-only run's trace with.
pub fn read_columns(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let file = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.build())
        .with_context(|| format!("cannot read {}", path.display()))?;
    let names: Vec<String> = reader.schema().fields().iter().map(|f| f.name().clone()).collect();
    let mut out = vec![Vec::new(); names.len()];
    for batch in reader {
        let batch = batch.with_context(|| format!("cannot read {}", path.display()))?;
        for (k, col) in batch.columns().iter().enumerate() {
            let any = col.as_any();
            if let Some(a) = any.downcast_ref::<Float64Array>() {
                out[k].extend(a.values().iter().copied());
            } else if let Some(a) = any.downcast_ref::<UInt32Array>() {
                out[k].extend(a.values().iter().map(|v| *v as f64));
            } else {
                bail!("{}: column {:?} is {}, not Float64 or UInt32", path.display(), names[k], col.data_type());
            }
        }
    }
    Ok((names, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_f32_widens_to_the_f64_of_its_csv_digits() {
        assert_eq!(widen(0.1), 0.1);
        assert_ne!(0.1f32 as f64, 0.1);
        assert!(widen(f32::NAN).is_nan());
        assert_eq!(widen(f32::INFINITY), f64::INFINITY);
    }
}
