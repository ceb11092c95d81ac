//! PX4's ULog files, read and written from the documented format (PX4 user
//! guide, "ULog File Format", version 1): a 16-byte header, then messages
//! of (u16 size, u8 type, payload). What is read: the formats ('F'), the
//! subscriptions ('A'), their data ('D'), the parameters ('P'; a later 'P'
//! of the same name wins, as a changed parameter does), the info strings
//! ('I'); the rest (logged strings, sync, dropout marks, defaults) is
//! skipped. A log with appended data or an unknown incompatible flag is
//! refused: its layout is not the one documented here. Data fields are
//! packed in their format's order (no alignment), nested formats flattened
//! as `outer.inner`, arrays as `name[i]`, as pyulog names them.
//!
//! No maintained Rust crate reads ULog today (docs/identify.md says which
//! were looked at), so this reader is quadtune's own; tests/identify.rs
//! reads its files back with pyulog.

use anyhow::{anyhow, bail, Context, Result};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

const MAGIC: [u8; 7] = [0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35];

/// A scalar field type of the format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
    Bool,
    Char,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "int8_t" => Scalar::I8,
            "uint8_t" => Scalar::U8,
            "int16_t" => Scalar::I16,
            "uint16_t" => Scalar::U16,
            "int32_t" => Scalar::I32,
            "uint32_t" => Scalar::U32,
            "int64_t" => Scalar::I64,
            "uint64_t" => Scalar::U64,
            "float" => Scalar::F32,
            "double" => Scalar::F64,
            "bool" => Scalar::Bool,
            "char" => Scalar::Char,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 | Scalar::Bool | Scalar::Char => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }

    fn read(self, b: &[u8]) -> f64 {
        let a = |n: usize| -> [u8; 8] {
            let mut x = [0u8; 8];
            x[..n].copy_from_slice(&b[..n]);
            x
        };
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 | Scalar::Bool | Scalar::Char => b[0] as f64,
            Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::I64 => i64::from_le_bytes(a(8)) as f64,
            Scalar::U64 => u64::from_le_bytes(a(8)) as f64,
            Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(a(8)),
        }
    }
}

/// One flattened field: its pyulog name, byte offset and type.
#[derive(Debug, Clone)]
struct Field {
    name: String,
    offset: usize,
    ty: Scalar,
}

/// A parsed ULog file.
#[derive(Debug, Default)]
pub struct Ulog {
    /// Raw formats: name → "type name" fields in order.
    formats: HashMap<String, Vec<(String, String)>>,
    /// msg_id → (topic, multi_id).
    subscriptions: HashMap<u16, (String, u8)>,
    /// msg_id → payloads (the data after the msg_id).
    data: HashMap<u16, Vec<Vec<u8>>>,
    /// Parameters by name (the last value logged).
    pub params: BTreeMap<String, f64>,
    /// Info strings ('I' with a char[] value) by key name.
    pub info: BTreeMap<String, String>,
}

/// A topic's samples: the `timestamp` field (µs) and the asked fields.
#[derive(Debug, Clone, Default)]
pub struct Topic {
    pub timestamp: Vec<u64>,
    pub values: Vec<Vec<f64>>,
}

fn cut<'a>(b: &'a [u8], at: &mut usize, n: usize, what: &str) -> Result<&'a [u8]> {
    let end = at.checked_add(n).filter(|e| *e <= b.len());
    let Some(end) = end else {
        bail!("truncated {what} message");
    };
    let s = &b[*at..end];
    *at = end;
    Ok(s)
}

fn text(b: &[u8]) -> Result<String> {
    String::from_utf8(b.to_vec()).map_err(|_| anyhow!("a name that is not UTF-8"))
}

impl Ulog {
    /// Reads a ULog file (at most `max_bytes`).
    pub fn read(path: &Path, max_bytes: u64) -> Result<Ulog> {
        let len = std::fs::metadata(path)
            .with_context(|| format!("cannot read {}", path.display()))?
            .len();
        if len > max_bytes {
            bail!(
                "{} is {len} bytes, over the {max_bytes}-byte limit for a log",
                path.display()
            );
        }
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        Ulog::parse(&bytes)
            .with_context(|| format!("{} is not a readable ULog file", path.display()))
    }

    /// Parses a ULog file's bytes.
    pub fn parse(b: &[u8]) -> Result<Ulog> {
        if b.len() < 16 || b[..7] != MAGIC {
            bail!("no ULog header (the file must start with \"ULog\" and 0x01 0x12 0x35)");
        }
        let mut log = Ulog::default();
        let mut at = 16usize;
        while at + 3 <= b.len() {
            let size = u16::from_le_bytes([b[at], b[at + 1]]) as usize;
            let kind = b[at + 2];
            at += 3;
            if at + size > b.len() {
                // A log cut off mid-message (power loss): keep what is whole.
                break;
            }
            let m = &b[at..at + size];
            at += size;
            log.message(kind, m)?;
        }
        Ok(log)
    }

    fn message(&mut self, kind: u8, m: &[u8]) -> Result<()> {
        let mut i = 0usize;
        match kind {
            b'B' => {
                if let Some(f) = m.get(8..16) {
                    if f[0] & 1 != 0 {
                        bail!("the log has appended data (incompat flag 0), which this reader does not read");
                    }
                    if f[0] & !1 != 0 || f[1..].iter().any(|x| *x != 0) {
                        bail!("the log has an unknown incompatible flag");
                    }
                }
            }
            b'F' => {
                let s = text(m)?;
                let (name, fields) = s
                    .split_once(':')
                    .ok_or_else(|| anyhow!("a format without ':' ({s})"))?;
                let mut list = Vec::new();
                for f in fields.split(';').filter(|f| !f.is_empty()) {
                    let (ty, n) = f
                        .split_once(' ')
                        .ok_or_else(|| anyhow!("a format field without a name ({f})"))?;
                    list.push((ty.to_string(), n.to_string()));
                }
                self.formats.insert(name.to_string(), list);
            }
            b'A' => {
                let multi = cut(m, &mut i, 1, "subscription")?[0];
                let id = cut(m, &mut i, 2, "subscription")?;
                let id = u16::from_le_bytes([id[0], id[1]]);
                self.subscriptions.insert(id, (text(&m[i..])?, multi));
            }
            b'D' => {
                let id = cut(m, &mut i, 2, "data")?;
                let id = u16::from_le_bytes([id[0], id[1]]);
                self.data.entry(id).or_default().push(m[i..].to_vec());
            }
            b'P' | b'I' => {
                let n = cut(m, &mut i, 1, "parameter")?[0] as usize;
                let key = text(cut(m, &mut i, n, "parameter")?)?;
                let (ty, name) = key
                    .split_once(' ')
                    .ok_or_else(|| anyhow!("a key without a type ({key})"))?;
                let value = &m[i..];
                if kind == b'I' {
                    if ty.starts_with("char") {
                        self.info
                            .insert(name.to_string(), String::from_utf8_lossy(value).into());
                    }
                } else {
                    let s = Scalar::parse(ty)
                        .ok_or_else(|| anyhow!("parameter {name} of type {ty}"))?;
                    if value.len() < s.size() {
                        bail!("truncated parameter {name}");
                    }
                    self.params.insert(name.to_string(), s.read(value));
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// The format's fields flattened, with offsets.
    fn flatten(
        &self,
        format: &str,
        prefix: &str,
        base: usize,
        out: &mut Vec<Field>,
        depth: usize,
    ) -> Result<usize> {
        if depth > 8 {
            bail!("format {format} nests too deep");
        }
        let fields = self
            .formats
            .get(format)
            .ok_or_else(|| anyhow!("no format for {format}"))?;
        let mut off = base;
        for (ty, name) in fields {
            let (elem, count) = match ty.split_once('[') {
                Some((e, n)) => (
                    e,
                    n.trim_end_matches(']')
                        .parse::<usize>()
                        .map_err(|_| anyhow!("a bad array length in {ty}"))?,
                ),
                None => (ty.as_str(), 1),
            };
            for k in 0..count {
                let full = if ty.contains('[') {
                    format!("{prefix}{name}[{k}]")
                } else {
                    format!("{prefix}{name}")
                };
                match Scalar::parse(elem) {
                    Some(s) => {
                        out.push(Field {
                            name: full,
                            offset: off,
                            ty: s,
                        });
                        off += s.size();
                    }
                    None => {
                        let end = self.flatten(elem, &format!("{full}."), off, out, depth + 1)?;
                        off = end;
                    }
                }
            }
        }
        Ok(off)
    }

    /// Which topics were subscribed, with their instances.
    pub fn topics(&self) -> Vec<(String, u8)> {
        let mut v: Vec<_> = self.subscriptions.values().cloned().collect();
        v.sort();
        v.dedup();
        v
    }

    /// Whether `topic` instance `multi` has data.
    pub fn has(&self, topic: &str, multi: u8) -> bool {
        self.subscriptions.iter().any(|(id, (n, m))| {
            n == topic && *m == multi && self.data.get(id).is_some_and(|d| !d.is_empty())
        })
    }

    /// The samples of `topic` instance `multi`: its `timestamp` and the
    /// named fields (pyulog's names), in the order logged.
    pub fn topic(&self, topic: &str, multi: u8, fields: &[&str]) -> Result<Topic> {
        let id = self
            .subscriptions
            .iter()
            .find(|(_, (n, m))| n == topic && *m == multi)
            .map(|(id, _)| *id)
            .ok_or_else(|| anyhow!("the log has no topic {topic}"))?;
        let mut flat = Vec::new();
        self.flatten(topic, "", 0, &mut flat, 0)?;
        let find = |name: &str| {
            flat.iter()
                .find(|f| f.name == name)
                .cloned()
                .ok_or_else(|| anyhow!("topic {topic} has no field {name}"))
        };
        let ts = find("timestamp")?;
        let wanted: Vec<Field> = fields.iter().map(|f| find(f)).collect::<Result<_>>()?;
        let mut out = Topic::default();
        for d in self.data.get(&id).map(Vec::as_slice).unwrap_or(&[]) {
            let get = |f: &Field| -> Result<f64> {
                let b = d
                    .get(f.offset..f.offset + f.ty.size())
                    .ok_or_else(|| anyhow!("a {topic} sample shorter than its format"))?;
                Ok(f.ty.read(b))
            };
            let t = d
                .get(ts.offset..ts.offset + 8)
                .ok_or_else(|| anyhow!("a {topic} sample without its timestamp"))?;
            out.timestamp
                .push(u64::from_le_bytes(t.try_into().expect("8 bytes")));
            out.values
                .push(wanted.iter().map(get).collect::<Result<_>>()?);
        }
        Ok(out)
    }
}

/// A ULog writer: the header, the formats, parameters, subscriptions and
/// data messages, in that order (what a test or `quadtune synth-log` needs;
/// PX4's logger writes the same messages).
pub struct UlogWriter {
    bytes: Vec<u8>,
    ids: Vec<String>,
    /// Subscriptions not yet written: every format comes first (pyulog
    /// reads formats only before the first subscription).
    pending: Vec<Vec<u8>>,
}

impl UlogWriter {
    /// Starts a log stamped `start_us`.
    pub fn new(start_us: u64) -> UlogWriter {
        let mut bytes = MAGIC.to_vec();
        bytes.push(1);
        bytes.extend_from_slice(&start_us.to_le_bytes());
        let mut w = UlogWriter {
            bytes,
            ids: Vec::new(),
            pending: Vec::new(),
        };
        w.message(b'B', &[0u8; 40]);
        w
    }

    fn message(&mut self, kind: u8, payload: &[u8]) {
        self.bytes
            .extend_from_slice(&(payload.len() as u16).to_le_bytes());
        self.bytes.push(kind);
        self.bytes.extend_from_slice(payload);
    }

    /// An 'I' info string.
    pub fn info(&mut self, key: &str, value: &str) {
        let k = format!("char[{}] {key}", value.len());
        let mut p = vec![k.len() as u8];
        p.extend_from_slice(k.as_bytes());
        p.extend_from_slice(value.as_bytes());
        self.message(b'I', &p);
    }

    /// A float parameter.
    pub fn param_f32(&mut self, name: &str, v: f32) {
        let k = format!("float {name}");
        let mut p = vec![k.len() as u8];
        p.extend_from_slice(k.as_bytes());
        p.extend_from_slice(&v.to_le_bytes());
        self.message(b'P', &p);
    }

    /// An int32 parameter.
    pub fn param_i32(&mut self, name: &str, v: i32) {
        let k = format!("int32_t {name}");
        let mut p = vec![k.len() as u8];
        p.extend_from_slice(k.as_bytes());
        p.extend_from_slice(&v.to_le_bytes());
        self.message(b'P', &p);
    }

    /// A topic of `uint64_t timestamp` then float fields (`name` or
    /// `name[n]`), subscribed as instance 0; returns its msg_id.
    pub fn topic(&mut self, name: &str, fields: &[(&str, usize)]) -> u16 {
        let mut f = format!("{name}:uint64_t timestamp;");
        for (n, count) in fields {
            if *count == 1 {
                f += &format!("float {n};");
            } else {
                f += &format!("float[{count}] {n};");
            }
        }
        self.message(b'F', f.as_bytes());
        let id = self.ids.len() as u16;
        self.ids.push(name.to_string());
        let mut p = vec![0u8];
        p.extend_from_slice(&id.to_le_bytes());
        p.extend_from_slice(name.as_bytes());
        self.pending.push(p);
        id
    }

    /// One sample of topic `id`: its timestamp (µs) and every float in
    /// format order.
    pub fn data(&mut self, id: u16, timestamp_us: u64, values: &[f32]) {
        for a in std::mem::take(&mut self.pending) {
            self.message(b'A', &a);
        }
        let mut p = id.to_le_bytes().to_vec();
        p.extend_from_slice(&timestamp_us.to_le_bytes());
        for v in values {
            p.extend_from_slice(&v.to_le_bytes());
        }
        self.message(b'D', &p);
    }

    /// A dropout mark of `ms` milliseconds.
    pub fn dropout(&mut self, ms: u16) {
        self.message(b'O', &ms.to_le_bytes());
    }

    /// The file's bytes.
    pub fn finish(self) -> Vec<u8> {
        self.bytes
    }
}
