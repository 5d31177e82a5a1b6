//! Protobuf schemas as MCAP needs them: a `FileDescriptorSet` (the
//! `google/protobuf/descriptor.proto` messages, encoded), built from a small
//! static description of each `.proto` file.

use super::wire::Encoder;

/// A field's type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ty {
    Double,
    Int32,
    Int64,
    Uint32,
    Uint64,
    Bool,
    String,
    /// A message, by its full name (`.foxglove.Pose`).
    Message(&'static str),
    /// An enum, by its full name.
    Enum(&'static str),
}

impl Ty {
    /// `FieldDescriptorProto.Type`.
    fn code(self) -> u64 {
        match self {
            Ty::Double => 1,
            Ty::Int64 => 3,
            Ty::Uint64 => 4,
            Ty::Int32 => 5,
            Ty::Bool => 8,
            Ty::String => 9,
            Ty::Message(_) => 11,
            Ty::Uint32 => 13,
            Ty::Enum(_) => 14,
        }
    }

    fn type_name(self) -> Option<&'static str> {
        match self {
            Ty::Message(n) | Ty::Enum(n) => Some(n),
            _ => None,
        }
    }
}

/// One field.
#[derive(Debug, Clone, Copy)]
pub struct Field {
    pub name: &'static str,
    pub number: u32,
    pub ty: Ty,
    pub repeated: bool,
}

/// A field of type `ty`.
#[must_use]
pub const fn field(name: &'static str, number: u32, ty: Ty) -> Field {
    Field {
        name,
        number,
        ty,
        repeated: false,
    }
}

/// A repeated (packed, for scalars) field of type `ty`.
#[must_use]
pub const fn repeated(name: &'static str, number: u32, ty: Ty) -> Field {
    Field {
        name,
        number,
        ty,
        repeated: true,
    }
}

/// An enum.
#[derive(Debug, Clone, Copy)]
pub struct Enum {
    pub name: &'static str,
    pub values: &'static [(&'static str, i32)],
}

/// A message, with its nested enums.
#[derive(Debug, Clone, Copy)]
pub struct Message {
    pub name: &'static str,
    pub fields: &'static [Field],
    pub enums: &'static [Enum],
}

/// A `.proto` file.
#[derive(Debug, Clone, Copy)]
pub struct File {
    pub name: &'static str,
    pub package: &'static str,
    pub dependencies: &'static [&'static str],
    pub enums: &'static [Enum],
    pub messages: &'static [Message],
}

fn lower_camel(name: &str) -> String {
    let mut out = String::new();
    let mut upper = false;
    for c in name.chars() {
        if c == '_' {
            upper = true;
        } else if upper {
            out.extend(c.to_uppercase());
            upper = false;
        } else {
            out.push(c);
        }
    }
    out
}

fn encode_enum(e: &mut Encoder, en: &Enum) {
    e.bytes(1, en.name.as_bytes());
    for (name, number) in en.values {
        e.message(2, |v| {
            v.bytes(1, name.as_bytes());
            v.int(2, i64::from(*number));
        });
    }
}

fn encode_message(e: &mut Encoder, m: &Message) {
    e.bytes(1, m.name.as_bytes());
    for f in m.fields {
        e.message(2, |d| {
            d.bytes(1, f.name.as_bytes());
            d.uint(3, u64::from(f.number));
            d.uint(4, if f.repeated { 3 } else { 1 });
            d.uint(5, f.ty.code());
            if let Some(t) = f.ty.type_name() {
                d.bytes(6, t.as_bytes());
            }
            d.bytes(10, lower_camel(f.name).as_bytes());
        });
    }
    for en in m.enums {
        e.message(4, |d| encode_enum(d, en));
    }
}

/// The `FileDescriptorSet` of `files` (dependencies first).
#[must_use]
pub fn descriptor_set(files: &[&File]) -> Vec<u8> {
    let mut e = Encoder::default();
    for file in files {
        e.message(1, |f| {
            f.bytes(1, file.name.as_bytes());
            f.bytes(2, file.package.as_bytes());
            for d in file.dependencies {
                f.bytes(3, d.as_bytes());
            }
            for m in file.messages {
                f.message(4, |d| encode_message(d, m));
            }
            for en in file.enums {
                f.message(5, |d| encode_enum(d, en));
            }
            f.bytes(12, b"proto3");
        });
    }
    e.buf
}
