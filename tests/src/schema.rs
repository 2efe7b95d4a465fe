//! The message schema as text, derived from the types themselves through serde: a serializer that
//! writes each value's *shape* (struct and field names in order, primitive types, enum variants with
//! their postcard tags, array lengths) instead of its bytes.
//!
//! `tests/tests/protocol_schema.rs` hashes this text (FNV-1a) and checks it against each controller's
//! `SCHEMA` constant, so the hash an image reports in its `Identity` changes whenever a byte layout
//! does, and writes it to `docs/protocol-schema/`, which the protocol document points to.

use serde::ser::{self, Serialize};
use std::fmt;

/// The shape of `v` as one line of text, e.g. `Configure { control_rate_hz: f32, hold_ticks: u16, … }`.
pub fn shape<T: Serialize + ?Sized>(v: &T) -> String {
    v.serialize(Shape).unwrap_or_else(|e| format!("<{e}>"))
}

/// Why a value's shape could not be written (never, for the wire types).
#[derive(Debug)]
pub struct Unsupported(String);

impl fmt::Display for Unsupported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Unsupported {}

impl ser::Error for Unsupported {
    fn custom<M: fmt::Display>(msg: M) -> Self {
        Unsupported(msg.to_string())
    }
}

/// The shape serializer.
#[derive(Clone, Copy, Debug)]
pub struct Shape;

/// Elements of a sequence, tuple or struct, as they are written.
#[derive(Debug, Default)]
pub struct Parts {
    head: String,
    fields: Vec<String>,
    kind: PartsKind,
}

#[derive(Debug, Default, PartialEq)]
enum PartsKind {
    #[default]
    Seq,
    Tuple,
    Struct,
}

impl Parts {
    fn finish(self) -> String {
        match self.kind {
            // postcard: a varint length, then the elements (`heapless::Vec`).
            PartsKind::Seq => match self.fields.first() {
                Some(f) => format!("{}[{f}]", self.head),
                None => format!("{}[?]", self.head),
            },
            // postcard: the elements, no length (arrays, nalgebra vectors, tuples).
            PartsKind::Tuple => {
                let n = self.fields.len();
                match self.fields.first() {
                    Some(f) if self.fields.iter().all(|x| x == f) => format!("{}[{f}; {n}]", self.head),
                    _ => format!("{}({})", self.head, self.fields.join(", ")),
                }
            }
            PartsKind::Struct => format!("{} {{ {} }}", self.head, self.fields.join(", ")),
        }
    }
}

impl ser::SerializeSeq for Parts {
    type Ok = String;
    type Error = Unsupported;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Unsupported> {
        self.fields.push(shape(v));
        Ok(())
    }
    fn end(self) -> Result<String, Unsupported> {
        Ok(self.finish())
    }
}

macro_rules! tuple_like {
    ($($t:ident : $f:ident),*) => {$(
        impl ser::$t for Parts {
            type Ok = String;
            type Error = Unsupported;
            fn $f<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Unsupported> {
                self.fields.push(shape(v));
                Ok(())
            }
            fn end(self) -> Result<String, Unsupported> {
                Ok(self.finish())
            }
        }
    )*};
}
tuple_like!(SerializeTuple: serialize_element, SerializeTupleStruct: serialize_field, SerializeTupleVariant: serialize_field);

impl ser::SerializeStruct for Parts {
    type Ok = String;
    type Error = Unsupported;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> Result<(), Unsupported> {
        self.fields.push(format!("{key}: {}", shape(v)));
        Ok(())
    }
    fn end(self) -> Result<String, Unsupported> {
        Ok(self.finish())
    }
}

impl ser::SerializeStructVariant for Parts {
    type Ok = String;
    type Error = Unsupported;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> Result<(), Unsupported> {
        self.fields.push(format!("{key}: {}", shape(v)));
        Ok(())
    }
    fn end(self) -> Result<String, Unsupported> {
        Ok(self.finish())
    }
}

impl ser::SerializeMap for Parts {
    type Ok = String;
    type Error = Unsupported;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, _: &T) -> Result<(), Unsupported> {
        Err(Unsupported("maps are not wire types".into()))
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, _: &T) -> Result<(), Unsupported> {
        Err(Unsupported("maps are not wire types".into()))
    }
    fn end(self) -> Result<String, Unsupported> {
        Err(Unsupported("maps are not wire types".into()))
    }
}

fn variant(name: &str, index: u32, v: &str) -> String {
    format!("{name}::{v}#{index}")
}

impl ser::Serializer for Shape {
    type Ok = String;
    type Error = Unsupported;
    type SerializeSeq = Parts;
    type SerializeTuple = Parts;
    type SerializeTupleStruct = Parts;
    type SerializeTupleVariant = Parts;
    type SerializeMap = Parts;
    type SerializeStruct = Parts;
    type SerializeStructVariant = Parts;

    fn serialize_bool(self, _: bool) -> Result<String, Unsupported> {
        Ok("bool".into())
    }
    fn serialize_i8(self, _: i8) -> Result<String, Unsupported> {
        Ok("i8".into())
    }
    fn serialize_i16(self, _: i16) -> Result<String, Unsupported> {
        Ok("i16".into())
    }
    fn serialize_i32(self, _: i32) -> Result<String, Unsupported> {
        Ok("i32".into())
    }
    fn serialize_i64(self, _: i64) -> Result<String, Unsupported> {
        Ok("i64".into())
    }
    fn serialize_u8(self, _: u8) -> Result<String, Unsupported> {
        Ok("u8".into())
    }
    fn serialize_u16(self, _: u16) -> Result<String, Unsupported> {
        Ok("u16".into())
    }
    fn serialize_u32(self, _: u32) -> Result<String, Unsupported> {
        Ok("u32".into())
    }
    fn serialize_u64(self, _: u64) -> Result<String, Unsupported> {
        Ok("u64".into())
    }
    fn serialize_f32(self, _: f32) -> Result<String, Unsupported> {
        Ok("f32".into())
    }
    fn serialize_f64(self, _: f64) -> Result<String, Unsupported> {
        Ok("f64".into())
    }
    fn serialize_char(self, _: char) -> Result<String, Unsupported> {
        Ok("char".into())
    }
    fn serialize_str(self, _: &str) -> Result<String, Unsupported> {
        Ok("str".into())
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<String, Unsupported> {
        Ok("bytes".into())
    }
    fn serialize_none(self) -> Result<String, Unsupported> {
        Ok("Option<?>".into())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<String, Unsupported> {
        Ok(format!("Option<{}>", shape(v)))
    }
    fn serialize_unit(self) -> Result<String, Unsupported> {
        Ok("()".into())
    }
    fn serialize_unit_struct(self, name: &'static str) -> Result<String, Unsupported> {
        Ok(name.into())
    }
    fn serialize_unit_variant(self, name: &'static str, i: u32, v: &'static str) -> Result<String, Unsupported> {
        Ok(variant(name, i, v))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, name: &'static str, v: &T) -> Result<String, Unsupported> {
        Ok(format!("{name}({})", shape(v)))
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        name: &'static str,
        i: u32,
        var: &'static str,
        v: &T,
    ) -> Result<String, Unsupported> {
        Ok(format!("{}({})", variant(name, i, var), shape(v)))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Parts, Unsupported> {
        Ok(Parts { kind: PartsKind::Seq, ..Default::default() })
    }
    fn serialize_tuple(self, _: usize) -> Result<Parts, Unsupported> {
        Ok(Parts { kind: PartsKind::Tuple, ..Default::default() })
    }
    fn serialize_tuple_struct(self, name: &'static str, _: usize) -> Result<Parts, Unsupported> {
        Ok(Parts { head: name.into(), kind: PartsKind::Tuple, ..Default::default() })
    }
    fn serialize_tuple_variant(
        self,
        name: &'static str,
        i: u32,
        v: &'static str,
        _: usize,
    ) -> Result<Parts, Unsupported> {
        Ok(Parts { head: variant(name, i, v), kind: PartsKind::Tuple, ..Default::default() })
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Parts, Unsupported> {
        Err(Unsupported("maps are not wire types".into()))
    }
    fn serialize_struct(self, name: &'static str, _: usize) -> Result<Parts, Unsupported> {
        Ok(Parts { head: name.into(), kind: PartsKind::Struct, ..Default::default() })
    }
    fn serialize_struct_variant(
        self,
        name: &'static str,
        i: u32,
        v: &'static str,
        _: usize,
    ) -> Result<Parts, Unsupported> {
        Ok(Parts { head: variant(name, i, v), kind: PartsKind::Struct, ..Default::default() })
    }
}
