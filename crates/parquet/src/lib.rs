//! Sweep tables as Parquet: one typed column per table column (whole numbers as 64-bit
//! integers, numbers as doubles with nulls where there is no data, text as UTF-8), so
//! pandas, pyarrow, polars, R's arrow and DuckDB read them with their types. Kept in a
//! crate of its own so that the simulation and its tests never compile arrow.

#![warn(missing_docs)]

use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::file::properties::WriterProperties;
use preyswarm_sim::sweep::Column;
use std::sync::Arc;

/// The table as the bytes of a Parquet file, with `metadata` (key, value) pairs in its
/// footer (the plan's hash, the preyswarm version).
pub fn write(columns: &[(String, Column)], metadata: &[(&str, &str)]) -> Result<Vec<u8>, String> {
    let mut fields = Vec::with_capacity(columns.len());
    let mut arrays: Vec<ArrayRef> = Vec::with_capacity(columns.len());
    for (name, c) in columns {
        let (ty, nullable, array): (DataType, bool, ArrayRef) = match c {
            Column::Int(v) => (DataType::Int64, false, Arc::new(Int64Array::from(v.clone()))),
            Column::Float(v) => (DataType::Float64, true, Arc::new(Float64Array::from(v.clone()))),
            Column::Text(v) => (DataType::Utf8, false, Arc::new(StringArray::from(v.clone()))),
        };
        fields.push(Field::new(name, ty, nullable));
        arrays.push(array);
    }
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(|e| e.to_string())?;
    let kv =
        metadata.iter().map(|(k, v)| parquet::file::metadata::KeyValue::new(k.to_string(), v.to_string())).collect();
    let props = WriterProperties::builder().set_key_value_metadata(Some(kv)).set_created_by("preyswarm".into()).build();
    let mut out = Vec::new();
    let mut w = ArrowWriter::try_new(&mut out, schema, Some(props)).map_err(|e| e.to_string())?;
    w.write(&batch).map_err(|e| e.to_string())?;
    w.close().map_err(|e| e.to_string())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::Array;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

    #[test]
    fn a_table_reads_back_with_its_types_values_and_nulls() {
        let cols = vec![
            ("colony.robots".to_string(), Column::Int(vec![2, 4])),
            ("nu".to_string(), Column::Float(vec![Some(4.5), None])),
            ("preyswarm_version".to_string(), Column::Text(vec!["0.1.0".into(), "0.1.0".into()])),
        ];
        let bytes = write(&cols, &[("plan_hash", "abc")]).unwrap();
        let reader = ParquetRecordBatchReaderBuilder::try_new(bytes::Bytes::from(bytes)).unwrap();
        let meta = reader.metadata().file_metadata().key_value_metadata().unwrap().clone();
        assert!(meta.iter().any(|kv| kv.key == "plan_hash" && kv.value.as_deref() == Some("abc")));
        let batch = reader.build().unwrap().next().unwrap().unwrap();
        let schema = batch.schema();
        assert_eq!(schema.field(0).data_type(), &DataType::Int64);
        assert_eq!(schema.field(1).data_type(), &DataType::Float64);
        assert_eq!(schema.field(2).data_type(), &DataType::Utf8);
        let robots = batch.column(0).as_any().downcast_ref::<Int64Array>().unwrap();
        assert_eq!(robots.values(), &[2, 4]);
        let nu = batch.column(1).as_any().downcast_ref::<Float64Array>().unwrap();
        assert_eq!((nu.value(0), nu.is_null(1)), (4.5, true));
    }
}
