//! The ULog file format (PX4's logs, read by pyulog, Flight Review and PlotJuggler): the
//! header and each message kind, encoded into bytes.
//!
//! Pure encoding; depends on nothing. Messages follow the ULog specification (version 1): a
//! 16-byte header, the flag bits, then messages of `u16 size, u8 type, payload`, little-endian
//! and without padding.

/// The file's magic bytes and format version.
const MAGIC: [u8; 7] = *b"ULog\x01\x12\x35";
const VERSION: u8 = 1;

/// One field of a message format: its ULog type (`float`, `uint64_t`, `float[4]`…) and name.
pub type Field = (&'static str, &'static str);

/// Encodes ULog messages into a byte buffer, taken out with [`Encoder::take`].
#[derive(Debug, Default)]
pub struct Encoder {
    buf: Vec<u8>,
}

impl Encoder {
    /// The header and the flag bits of a file whose logging started at `timestamp_us`.
    pub fn start(timestamp_us: u64) -> Encoder {
        let mut e = Encoder::default();
        e.buf.extend_from_slice(&MAGIC);
        e.buf.push(VERSION);
        e.buf.extend_from_slice(&timestamp_us.to_le_bytes());
        // 'B': no compatible or incompatible flags, no appended data.
        e.message(b'B', &[0u8; 40]);
        e
    }

    fn message(&mut self, kind: u8, payload: &[u8]) {
        let size = u16::try_from(payload.len()).expect("a ULog message holds at most 64 KiB");
        self.buf.extend_from_slice(&size.to_le_bytes());
        self.buf.push(kind);
        self.buf.extend_from_slice(payload);
    }

    /// 'F': the format of message `name` (its first field is `uint64_t timestamp`).
    pub fn format(&mut self, name: &str, fields: &[Field]) {
        let mut text = format!("{name}:");
        for (ty, field) in fields {
            text.push_str(&format!("{ty} {field};"));
        }
        self.message(b'F', text.as_bytes());
    }

    fn key_value(&mut self, kind: u8, key: &str, value: &[u8]) {
        let mut payload = vec![u8::try_from(key.len()).expect("a ULog key is short")];
        payload.extend_from_slice(key.as_bytes());
        payload.extend_from_slice(value);
        self.message(kind, &payload);
    }

    /// 'I': an information string (`sys_name`, `ver_hw`…).
    pub fn info(&mut self, key: &str, value: &str) {
        self.key_value(
            b'I',
            &format!("char[{}] {key}", value.len()),
            value.as_bytes(),
        );
    }

    /// 'I': an information integer (`time_ref_utc`…).
    pub fn info_i32(&mut self, key: &str, value: i32) {
        self.key_value(b'I', &format!("int32_t {key}"), &value.to_le_bytes());
    }

    /// 'P': a float parameter.
    pub fn param_f32(&mut self, name: &str, value: f32) {
        self.key_value(b'P', &format!("float {name}"), &value.to_le_bytes());
    }

    /// 'P': an integer parameter.
    pub fn param_i32(&mut self, name: &str, value: i32) {
        self.key_value(b'P', &format!("int32_t {name}"), &value.to_le_bytes());
    }

    /// 'A': messages of format `name`, instance 0, are logged under `msg_id`.
    pub fn subscribe(&mut self, msg_id: u16, name: &str) {
        let mut payload = vec![0u8];
        payload.extend_from_slice(&msg_id.to_le_bytes());
        payload.extend_from_slice(name.as_bytes());
        self.message(b'A', &payload);
    }

    /// 'D': one logged message, its fields packed as its format says.
    pub fn data(&mut self, msg_id: u16, fields: &[u8]) {
        let mut payload = msg_id.to_le_bytes().to_vec();
        payload.extend_from_slice(fields);
        self.message(b'D', &payload);
    }

    /// 'L': a logged text at syslog `level` (0 emergency … 7 debug), as PX4 logs its
    /// STATUSTEXTs.
    pub fn log(&mut self, level: u8, timestamp_us: u64, text: &str) {
        let mut payload = vec![b'0' + level.min(7)];
        payload.extend_from_slice(&timestamp_us.to_le_bytes());
        payload.extend_from_slice(text.as_bytes());
        self.message(b'L', &payload);
    }

    /// The bytes encoded since the last call.
    pub fn take(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.buf)
    }
}

/// A message's fields, packed in order.
#[derive(Debug, Default)]
pub struct Packed(pub Vec<u8>);

impl Packed {
    /// Starts a message at `timestamp_us`.
    pub fn at(timestamp_us: u64) -> Packed {
        Packed(timestamp_us.to_le_bytes().to_vec())
    }

    /// A `float` field.
    pub fn f32(mut self, v: f64) -> Packed {
        self.0.extend_from_slice(&(v as f32).to_le_bytes());
        self
    }

    /// A `double` field.
    pub fn f64(mut self, v: f64) -> Packed {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A `uint8_t` (or `bool`) field.
    pub fn u8(mut self, v: u8) -> Packed {
        self.0.push(v);
        self
    }

    /// A `uint32_t` field.
    pub fn u32(mut self, v: u32) -> Packed {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A `uint64_t` field.
    pub fn u64(mut self, v: u64) -> Packed {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }

    /// A `float[N]` field from a vector.
    pub fn f32s(self, v: &[f64]) -> Packed {
        v.iter().fold(self, |p, x| p.f32(*x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_header_flag_bits_and_messages_are_laid_out_as_the_specification_says() {
        let mut e = Encoder::start(0x0102_0304_0506_0708);
        e.format("t", &[("uint64_t", "timestamp"), ("float", "x")]);
        e.subscribe(3, "t");
        e.data(3, &Packed::at(5).f32(1.5).0);
        let b = e.take();
        assert_eq!(&b[..7], b"ULog\x01\x12\x35");
        assert_eq!(b[7], 1);
        assert_eq!(&b[8..16], &0x0102_0304_0506_0708u64.to_le_bytes());
        // 'B': 40 bytes.
        assert_eq!(&b[16..19], &[40, 0, b'B']);
        let f = 19 + 40;
        let text = b"t:uint64_t timestamp;float x;";
        assert_eq!(&b[f..f + 3], &[text.len() as u8, 0, b'F']);
        assert_eq!(&b[f + 3..f + 3 + text.len()], text);
        let a = f + 3 + text.len();
        assert_eq!(&b[a..a + 3 + 4], &[4, 0, b'A', 0, 3, 0, b't']);
        let d = a + 7;
        assert_eq!(&b[d..d + 5], &[14, 0, b'D', 3, 0]);
        assert_eq!(&b[d + 5..d + 13], &5u64.to_le_bytes());
        assert_eq!(&b[d + 13..], &1.5f32.to_le_bytes());
        assert!(e.take().is_empty());
    }
}
