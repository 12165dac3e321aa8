//! Rows of a struct as columns: each row goes through its `Serialize` implementation (so the
//! column names and order are the struct's fields, as its CSV has them, whatever fields it
//! gains), the values of each field gathered into one column.

use std::fmt;

use serde::Serialize;
use serde::ser::{self, Impossible};

/// One field's value in one row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// `None` (an empty CSV cell).
    Missing,
    /// An integer.
    Int(i64),
    /// A floating-point number (any f64, NaN and infinities included).
    Float(f64),
    /// A boolean.
    Bool(bool),
    /// Text.
    Str(String),
}

/// A column's values, typed by what its cells hold.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Every cell an integer.
    Int(Vec<i64>),
    /// Floats; integers with missing cells; and columns with every cell missing (NaN there).
    Float(Vec<f64>),
    /// Every cell a boolean.
    Bool(Vec<bool>),
    /// Text (None where missing), and anything mixed.
    Text(Vec<Option<String>>),
}

/// Why a row cannot become cells (a field of a kind a CSV cell cannot hold).
#[derive(Debug)]
pub struct ColumnError(String);

impl fmt::Display for ColumnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ColumnError {}

impl ser::Error for ColumnError {
    fn custom<T: fmt::Display>(message: T) -> Self {
        ColumnError(message.to_string())
    }
}

fn unsupported(what: &str) -> ColumnError {
    ColumnError(format!(
        "a result field holds {what}, which a column cannot"
    ))
}

/// Serialises one value into a cell, or a struct into its (field, cell) pairs.
struct CellSerializer;

/// A row: its fields in order.
struct Row(Vec<(&'static str, Cell)>);

impl ser::SerializeStruct for Row {
    type Ok = Vec<(&'static str, Cell)>;
    type Error = ColumnError;

    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), ColumnError> {
        self.0.push((key, value.serialize(CellSerializer)?));
        Ok(())
    }

    fn end(self) -> Result<Self::Ok, ColumnError> {
        Ok(self.0)
    }
}

/// The top level: only a struct is a row.
struct RowSerializer;

macro_rules! refuse {
    ($($method:ident($($arg:ty),*)),* $(,)?) => {
        $(fn $method(self, $(_: $arg),*) -> Result<Self::Ok, ColumnError> {
            Err(unsupported(stringify!($method)))
        })*
    };
}

impl ser::Serializer for RowSerializer {
    type Ok = Vec<(&'static str, Cell)>;
    type Error = ColumnError;
    type SerializeSeq = Impossible<Self::Ok, ColumnError>;
    type SerializeTuple = Impossible<Self::Ok, ColumnError>;
    type SerializeTupleStruct = Impossible<Self::Ok, ColumnError>;
    type SerializeTupleVariant = Impossible<Self::Ok, ColumnError>;
    type SerializeMap = Impossible<Self::Ok, ColumnError>;
    type SerializeStruct = Row;
    type SerializeStructVariant = Impossible<Self::Ok, ColumnError>;

    refuse!(
        serialize_bool(bool),
        serialize_i8(i8),
        serialize_i16(i16),
        serialize_i32(i32),
        serialize_i64(i64),
        serialize_u8(u8),
        serialize_u16(u16),
        serialize_u32(u32),
        serialize_u64(u64),
        serialize_f32(f32),
        serialize_f64(f64),
        serialize_char(char),
        serialize_str(&str),
        serialize_bytes(&[u8]),
        serialize_none(),
        serialize_unit(),
        serialize_unit_struct(&'static str),
        serialize_unit_variant(&'static str, u32, &'static str),
    );

    fn serialize_some<T: Serialize + ?Sized>(self, _: &T) -> Result<Self::Ok, ColumnError> {
        Err(unsupported("an optional row"))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<Self::Ok, ColumnError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<Self::Ok, ColumnError> {
        Err(unsupported("an enum row"))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, ColumnError> {
        Err(unsupported("a sequence row"))
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, ColumnError> {
        Err(unsupported("a tuple row"))
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, ColumnError> {
        Err(unsupported("a tuple row"))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, ColumnError> {
        Err(unsupported("an enum row"))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, ColumnError> {
        Err(unsupported("a map row"))
    }
    fn serialize_struct(
        self,
        _: &'static str,
        fields: usize,
    ) -> Result<Self::SerializeStruct, ColumnError> {
        Ok(Row(Vec::with_capacity(fields)))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, ColumnError> {
        Err(unsupported("an enum row"))
    }
}

impl ser::Serializer for CellSerializer {
    type Ok = Cell;
    type Error = ColumnError;
    type SerializeSeq = Impossible<Cell, ColumnError>;
    type SerializeTuple = Impossible<Cell, ColumnError>;
    type SerializeTupleStruct = Impossible<Cell, ColumnError>;
    type SerializeTupleVariant = Impossible<Cell, ColumnError>;
    type SerializeMap = Impossible<Cell, ColumnError>;
    type SerializeStruct = Impossible<Cell, ColumnError>;
    type SerializeStructVariant = Impossible<Cell, ColumnError>;

    fn serialize_bool(self, v: bool) -> Result<Cell, ColumnError> {
        Ok(Cell::Bool(v))
    }
    fn serialize_i8(self, v: i8) -> Result<Cell, ColumnError> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_i16(self, v: i16) -> Result<Cell, ColumnError> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_i32(self, v: i32) -> Result<Cell, ColumnError> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_i64(self, v: i64) -> Result<Cell, ColumnError> {
        Ok(Cell::Int(v))
    }
    fn serialize_u8(self, v: u8) -> Result<Cell, ColumnError> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_u16(self, v: u16) -> Result<Cell, ColumnError> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_u32(self, v: u32) -> Result<Cell, ColumnError> {
        Ok(Cell::Int(v.into()))
    }
    fn serialize_u64(self, v: u64) -> Result<Cell, ColumnError> {
        i64::try_from(v)
            .map(Cell::Int)
            .map_err(|_| ColumnError(format!("the integer {v} does not fit an int64 column")))
    }
    fn serialize_f32(self, v: f32) -> Result<Cell, ColumnError> {
        Ok(Cell::Float(v.into()))
    }
    fn serialize_f64(self, v: f64) -> Result<Cell, ColumnError> {
        Ok(Cell::Float(v))
    }
    fn serialize_char(self, v: char) -> Result<Cell, ColumnError> {
        Ok(Cell::Str(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> Result<Cell, ColumnError> {
        Ok(Cell::Str(v.to_string()))
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<Cell, ColumnError> {
        Err(unsupported("bytes"))
    }
    fn serialize_none(self) -> Result<Cell, ColumnError> {
        Ok(Cell::Missing)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<Cell, ColumnError> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<Cell, ColumnError> {
        Ok(Cell::Missing)
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<Cell, ColumnError> {
        Ok(Cell::Missing)
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
    ) -> Result<Cell, ColumnError> {
        Ok(Cell::Str(variant.to_string()))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<Cell, ColumnError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<Cell, ColumnError> {
        Err(unsupported("an enum with data"))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, ColumnError> {
        Err(unsupported("a sequence"))
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, ColumnError> {
        Err(unsupported("a tuple"))
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, ColumnError> {
        Err(unsupported("a tuple"))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, ColumnError> {
        Err(unsupported("an enum with data"))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, ColumnError> {
        Err(unsupported("a map"))
    }
    fn serialize_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStruct, ColumnError> {
        Err(unsupported("a nested struct"))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, ColumnError> {
        Err(unsupported("an enum with data"))
    }
}

/// The cells of one column as the narrowest column that holds them all.
fn column(cells: Vec<Cell>) -> Column {
    let has = |f: fn(&Cell) -> bool| cells.iter().any(f);
    let missing = has(|c| matches!(c, Cell::Missing));
    let text = has(|c| matches!(c, Cell::Str(_)));
    let float = has(|c| matches!(c, Cell::Float(_)));
    let int = has(|c| matches!(c, Cell::Int(_)));
    let boolean = has(|c| matches!(c, Cell::Bool(_)));
    let numeric_only = !text && !boolean;
    if numeric_only && int && !float && !missing {
        return Column::Int(
            cells
                .into_iter()
                .map(|c| match c {
                    Cell::Int(v) => v,
                    _ => unreachable!("checked: integers only"),
                })
                .collect(),
        );
    }
    if numeric_only {
        // Floats, integers with gaps (as pandas reads such a CSV column), or all missing.
        return Column::Float(
            cells
                .into_iter()
                .map(|c| match c {
                    Cell::Int(v) => v as f64,
                    Cell::Float(v) => v,
                    _ => f64::NAN,
                })
                .collect(),
        );
    }
    if boolean && !text && !float && !int && !missing {
        return Column::Bool(
            cells
                .into_iter()
                .map(|c| matches!(c, Cell::Bool(true)))
                .collect(),
        );
    }
    Column::Text(
        cells
            .into_iter()
            .map(|c| match c {
                Cell::Missing => None,
                Cell::Str(s) => Some(s),
                Cell::Int(v) => Some(v.to_string()),
                Cell::Float(v) => Some(v.to_string()),
                Cell::Bool(v) => Some(v.to_string()),
            })
            .collect(),
    )
}

/// `rows` as (field name, column) in field order. With no rows the columns are `names`, empty.
pub fn columns<T: Serialize>(
    rows: &[T],
    names: &[&'static str],
) -> Result<Vec<(&'static str, Column)>, ColumnError> {
    let mut fields: Vec<&'static str> = Vec::new();
    let mut cells: Vec<Vec<Cell>> = Vec::new();
    for (k, row) in rows.iter().enumerate() {
        let pairs = row.serialize(RowSerializer)?;
        if k == 0 {
            fields = pairs.iter().map(|(name, _)| *name).collect();
            cells = fields
                .iter()
                .map(|_| Vec::with_capacity(rows.len()))
                .collect();
        }
        if pairs.len() != fields.len() || pairs.iter().zip(&fields).any(|((a, _), b)| a != b) {
            return Err(ColumnError(format!("row {k} has other fields than row 0")));
        }
        for (column, (_, cell)) in cells.iter_mut().zip(pairs) {
            column.push(cell);
        }
    }
    if rows.is_empty() {
        return Ok(names
            .iter()
            .map(|name| (*name, Column::Float(Vec::new())))
            .collect());
    }
    Ok(fields
        .into_iter()
        .zip(cells.into_iter().map(column))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Example {
        name: String,
        count: usize,
        value: f64,
        index: Option<usize>,
        extra: Option<String>,
        ok: bool,
    }

    #[test]
    fn fields_become_typed_columns_in_order() {
        let rows = [
            Example {
                name: "a".into(),
                count: 1,
                value: f64::INFINITY,
                index: None,
                extra: None,
                ok: true,
            },
            Example {
                name: "b".into(),
                count: 2,
                value: 0.5,
                index: Some(3),
                extra: None,
                ok: false,
            },
        ];
        let got = columns(&rows, &[]).unwrap();
        let names: Vec<&str> = got.iter().map(|(n, _)| *n).collect();
        assert_eq!(names, ["name", "count", "value", "index", "extra", "ok"]);
        assert_eq!(
            got[0].1,
            Column::Text(vec![Some("a".into()), Some("b".into())])
        );
        assert_eq!(got[1].1, Column::Int(vec![1, 2]));
        assert_eq!(got[2].1, Column::Float(vec![f64::INFINITY, 0.5]));
        match &got[3].1 {
            Column::Float(v) => assert!(v[0].is_nan() && v[1] == 3.0),
            other => panic!("{other:?}"),
        }
        match &got[4].1 {
            Column::Float(v) => assert!(v.iter().all(|x| x.is_nan())),
            other => panic!("{other:?}"),
        }
        assert_eq!(got[5].1, Column::Bool(vec![true, false]));
        let empty = columns::<Example>(&[], &["name"]).unwrap();
        assert_eq!(empty, vec![("name", Column::Float(Vec::new()))]);
    }
}
