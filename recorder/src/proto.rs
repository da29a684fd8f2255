//! Protobuf encoding of bus payloads, derived from their field tables: the payload's
//! `FIELDS` (bus-schema) is the one source for the wire layout, the README, and the
//! schema Foxglove decodes. Field `i` of the table is protobuf field number `i + 1`.

use bus_schema::layout::{FieldDesc, ScalarType};
use bus_schema::BusPayload;
use prost::encoding::{encode_key, encode_varint, WireType};
use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

/// Protobuf package of every recorded bus payload.
pub const PACKAGE: &str = "ghv";

/// Fully qualified schema name of payload `T`, e.g. `ghv.PlantState`.
pub fn schema_name<T: BusPayload>() -> String {
    format!("{PACKAGE}.{}", T::BASE_NAME)
}

fn is_text(f: &FieldDesc) -> bool {
    f.scalar == ScalarType::U8 && f.count > 1
}

/// Serialized `FileDescriptorSet` of payload `T` (MCAP schema encoding `protobuf`).
pub fn descriptor_set<T: BusPayload>() -> Vec<u8> {
    descriptor_set_for(T::BASE_NAME, T::FIELDS)
}

/// Serialized `FileDescriptorSet` for a message `name` with `fields`.
pub fn descriptor_set_for(name: &str, fields: &[FieldDesc]) -> Vec<u8> {
    let field = fields
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let (ty, label) = if is_text(f) {
                (Type::String, Label::Optional)
            } else {
                let t = match f.scalar {
                    ScalarType::F64 => Type::Double,
                    ScalarType::U64 => Type::Uint64,
                    ScalarType::I64 => Type::Int64,
                    ScalarType::U32 | ScalarType::U8 => Type::Uint32,
                };
                (
                    t,
                    if f.count > 1 {
                        Label::Repeated
                    } else {
                        Label::Optional
                    },
                )
            };
            FieldDescriptorProto {
                name: Some(f.name.to_string()),
                number: Some(i as i32 + 1),
                label: Some(label as i32),
                r#type: Some(ty as i32),
                json_name: Some(f.name.to_string()),
                ..Default::default()
            }
        })
        .collect();
    let file = FileDescriptorProto {
        name: Some(format!("{PACKAGE}/{name}.proto")),
        package: Some(PACKAGE.to_string()),
        message_type: vec![DescriptorProto {
            name: Some(name.to_string()),
            field,
            ..Default::default()
        }],
        syntax: Some("proto3".to_string()),
        ..Default::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// The bytes of a payload (payloads are `Pod`: `#[repr(C)]` with no padding, checked at
/// compile time by bus-schema).
pub fn payload_bytes<T: BusPayload>(p: &T) -> &[u8] {
    bytemuck::bytes_of(p)
}

fn field_key(num: u64, wire: WireType, out: &mut Vec<u8>) {
    // Field numbers are table indexes + 1, far below protobuf's 2^29 limit.
    encode_key(num as u32, wire, out);
}

fn read_scalar(bytes: &[u8], off: usize, s: ScalarType) -> u64 {
    let n = s_size(s);
    let mut b = [0u8; 8];
    b[..n].copy_from_slice(&bytes[off..off + n]);
    u64::from_le_bytes(b)
}

fn s_size(s: ScalarType) -> usize {
    match s {
        ScalarType::F64 | ScalarType::U64 | ScalarType::I64 => 8,
        ScalarType::U32 => 4,
        ScalarType::U8 => 1,
    }
}

/// Encodes payload bytes laid out as `fields` into protobuf, appending to `out`.
/// Every field is written, zeros included, so a Plot panel never sees a missing value.
pub fn encode_fields(fields: &[FieldDesc], bytes: &[u8], out: &mut Vec<u8>) {
    for (i, f) in fields.iter().enumerate() {
        let num = i as u64 + 1;
        if is_text(f) {
            let raw = &bytes[f.offset..f.offset + f.count];
            let end = raw.iter().position(|&c| c == 0).unwrap_or(raw.len());
            field_key(num, WireType::LengthDelimited, out);
            encode_varint(end as u64, out);
            out.extend_from_slice(&raw[..end]);
            continue;
        }
        let sz = s_size(f.scalar);
        if f.count > 1 {
            // Packed repeated field.
            let mut body = Vec::with_capacity(f.count * 9);
            for k in 0..f.count {
                let v = read_scalar(bytes, f.offset + k * sz, f.scalar);
                match f.scalar {
                    ScalarType::F64 => body.extend_from_slice(&v.to_le_bytes()),
                    _ => encode_varint(v, &mut body),
                }
            }
            field_key(num, WireType::LengthDelimited, out);
            encode_varint(body.len() as u64, out);
            out.extend_from_slice(&body);
            continue;
        }
        let v = read_scalar(bytes, f.offset, f.scalar);
        match f.scalar {
            ScalarType::F64 => {
                field_key(num, WireType::SixtyFourBit, out);
                out.extend_from_slice(&v.to_le_bytes());
            }
            _ => {
                field_key(num, WireType::Varint, out);
                encode_varint(v, out);
            }
        }
    }
}

/// Encodes payload `p` as protobuf into `out` (cleared first).
pub fn encode<T: BusPayload>(p: &T, out: &mut Vec<u8>) {
    out.clear();
    encode_fields(T::FIELDS, payload_bytes(p), out);
}

/// Value of a decoded field.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A double.
    F64(f64),
    /// An integer.
    U64(u64),
    /// Text.
    Text(String),
    /// A repeated field.
    List(Vec<Value>),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::F64(v) => write!(f, "{v:?}"),
            Value::U64(v) => write!(f, "{v}"),
            Value::Text(s) => write!(f, "{s}"),
            Value::List(l) => {
                let parts: Vec<String> = l.iter().map(|v| v.to_string()).collect();
                write!(f, "{}", parts.join(";"))
            }
        }
    }
}

/// Why a message could not be decoded.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("malformed protobuf message at byte {0}")]
pub struct DecodeError(pub usize);

fn read_varint(b: &[u8], pos: &mut usize) -> Result<u64, DecodeError> {
    let mut rest = b.get(*pos..).ok_or(DecodeError(*pos))?;
    let before = rest.len();
    let v = prost::encoding::decode_varint(&mut rest).map_err(|_| DecodeError(*pos))?;
    *pos += before - rest.len();
    Ok(v)
}

/// `b[pos..pos + len]`, or the offset where the message ends too early (a forged length
/// must not overflow or panic).
fn slice_at(b: &[u8], pos: usize, len: usize) -> Result<&[u8], DecodeError> {
    pos.checked_add(len)
        .and_then(|end| b.get(pos..end))
        .ok_or(DecodeError(pos))
}

/// Decodes a message written by [`encode_fields`] for `fields`, in field order.
pub fn decode_fields(fields: &[FieldDesc], b: &[u8]) -> Result<Vec<Value>, DecodeError> {
    let mut vals: Vec<Option<Value>> = vec![None; fields.len()];
    let mut pos = 0;
    while pos < b.len() {
        let key = read_varint(b, &mut pos)?;
        let (num, wire) = ((key >> 3) as usize, key & 7);
        let f = num
            .checked_sub(1)
            .and_then(|i| fields.get(i))
            .ok_or(DecodeError(pos))?;
        let v = match wire {
            0 => Value::U64(read_varint(b, &mut pos)?),
            1 => {
                let s = slice_at(b, pos, 8)?;
                pos += 8;
                Value::F64(f64::from_le_bytes(
                    s.try_into().map_err(|_| DecodeError(pos))?,
                ))
            }
            2 => {
                let len =
                    usize::try_from(read_varint(b, &mut pos)?).map_err(|_| DecodeError(pos))?;
                let s = slice_at(b, pos, len)?;
                pos += len;
                if is_text(f) {
                    Value::Text(String::from_utf8_lossy(s).into_owned())
                } else if f.scalar == ScalarType::F64 {
                    Value::List(
                        s.chunks_exact(8)
                            .map(|c| Value::F64(f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))))
                            .collect(),
                    )
                } else {
                    let mut p = 0;
                    let mut l = Vec::new();
                    while p < s.len() {
                        l.push(Value::U64(read_varint(s, &mut p)?));
                    }
                    Value::List(l)
                }
            }
            _ => return Err(DecodeError(pos)),
        };
        vals[num - 1] = Some(v);
    }
    Ok(vals
        .into_iter()
        .zip(fields)
        .map(|(v, f)| {
            v.unwrap_or(match f.scalar {
                ScalarType::F64 => Value::F64(0.0),
                _ => Value::U64(0),
            })
        })
        .collect())
}

/// Builds payload `T` from decoded field values (the inverse of [`encode`]).
pub fn payload_from_values<T: BusPayload>(vals: &[Value]) -> T {
    let mut p = T::default();
    let bytes = bytemuck::bytes_of_mut(&mut p);
    for (f, v) in T::FIELDS.iter().zip(vals) {
        let sz = s_size(f.scalar);
        let put = |bytes: &mut [u8], off: usize, v: &Value| {
            let raw = match (v, f.scalar) {
                (Value::F64(x), _) => x.to_bits(),
                (Value::U64(x), _) => *x,
                _ => 0,
            };
            bytes[off..off + sz].copy_from_slice(&raw.to_le_bytes()[..sz]);
        };
        match v {
            Value::Text(t) => {
                let n = t.len().min(f.count);
                bytes[f.offset..f.offset + n].copy_from_slice(&t.as_bytes()[..n]);
            }
            Value::List(l) => {
                for (k, x) in l.iter().take(f.count).enumerate() {
                    put(bytes, f.offset + k * sz, x);
                }
            }
            one => put(bytes, f.offset, one),
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use bus_schema::{Fault, PlantState};

    #[test]
    fn plant_state_round_trips_through_protobuf() {
        let mut s = PlantState {
            seq: 42,
            sim_time_ns: 420_000_000,
            mach: 6.01,
            alt_ft: 80_123.5,
            phi_rad: -1e-9,
            ..Default::default()
        };
        s.weight_lb = 199_000.25;
        let mut buf = Vec::new();
        encode(&s, &mut buf);
        let v = decode_fields(PlantState::FIELDS, &buf).unwrap();
        let idx = |n: &str| PlantState::FIELDS.iter().position(|f| f.name == n).unwrap();
        assert_eq!(v[idx("seq")], Value::U64(42));
        assert_eq!(v[idx("mach")], Value::F64(6.01));
        assert_eq!(v[idx("phi_rad")], Value::F64(-1e-9));
        assert_eq!(v[idx("weight_lb")], Value::F64(199_000.25));
        assert_eq!(payload_from_values::<PlantState>(&v), s);
        // prost decodes our descriptor: the schema is well-formed.
        let set = FileDescriptorSet::decode(descriptor_set::<PlantState>().as_slice()).unwrap();
        assert_eq!(
            set.file[0].message_type[0].field.len(),
            PlantState::FIELDS.len()
        );
    }

    #[test]
    fn fault_text_is_a_string() {
        let mut f = Fault::default();
        f.set_text("controller lost");
        let mut buf = Vec::new();
        encode(&f, &mut buf);
        let v = decode_fields(Fault::FIELDS, &buf).unwrap();
        assert!(v.contains(&Value::Text("controller lost".into())));
        assert!(decode_fields(Fault::FIELDS, &buf[..buf.len() - 3]).is_err());
    }
}
