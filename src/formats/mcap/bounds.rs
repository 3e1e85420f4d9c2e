//! Length checks on MCAP records before the mcap crate parses them: its parser reserves every
//! string's declared length (up to 4 GiB) before reading it, so a flipped bit in a length
//! would allocate without bound. [`check_record`] walks the length-prefixed fields of the
//! records hubwatch parses and refuses any length that runs past the end of its record.

use ::mcap::records::op;

struct Walk<'a> {
    data: &'a [u8],
    at: usize,
}

impl Walk<'_> {
    fn skip(&mut self, n: u64, what: &str) -> Result<(), String> {
        let left = (self.data.len() - self.at) as u64;
        if n > left {
            return Err(format!(
                "{what} of {n} bytes at offset {} runs past the end of its {}-byte record",
                self.at,
                self.data.len()
            ));
        }
        self.at += n as usize;
        Ok(())
    }

    fn len(&mut self, bytes: usize, what: &str) -> Result<u64, String> {
        let Some(b) = self.data.get(self.at..self.at + bytes) else {
            return Err(format!("record ends inside the length of its {what}"));
        };
        let mut v = [0u8; 8];
        v[..bytes].copy_from_slice(b);
        self.at += bytes;
        Ok(u64::from_le_bytes(v))
    }

    fn string(&mut self, what: &str) -> Result<(), String> {
        let n = self.len(4, what)?;
        self.skip(n, what)
    }

    fn bytes32(&mut self, what: &str) -> Result<(), String> {
        self.string(what)
    }

    fn bytes64(&mut self, what: &str) -> Result<(), String> {
        let n = self.len(8, what)?;
        self.skip(n, what)
    }

    fn string_map(&mut self, what: &str) -> Result<(), String> {
        let n = self.len(4, what)?;
        let end = self.at as u64 + n;
        self.skip(n, what)?;
        self.at -= n as usize;
        while (self.at as u64) < end {
            self.string(what)?;
            self.string(what)?;
        }
        if self.at as u64 != end {
            return Err(format!("{what}: an entry runs past the map's {n} bytes"));
        }
        Ok(())
    }
}

/// Checks every length-prefixed field of a record with `opcode` against the record's size.
/// Records hubwatch never parses (indexes, statistics, summary offsets) pass unchecked.
///
/// # Errors
/// The first length that runs past the record, naming the field.
pub fn check_record(opcode: u8, data: &[u8]) -> Result<(), String> {
    let mut w = Walk { data, at: 0 };
    match opcode {
        op::HEADER => {
            w.string("profile")?;
            w.string("library")
        }
        op::SCHEMA => {
            w.skip(2, "schema id")?;
            w.string("schema name")?;
            w.string("schema encoding")?;
            w.bytes32("schema data")
        }
        op::CHANNEL => {
            w.skip(4, "channel and schema ids")?;
            w.string("topic")?;
            w.string("message encoding")?;
            w.string_map("channel metadata")
        }
        op::MESSAGE => w.skip(22, "message header"),
        op::ATTACHMENT => {
            w.skip(16, "attachment times")?;
            w.string("attachment name")?;
            w.string("media type")?;
            w.bytes64("attachment data")?;
            w.skip(4, "attachment CRC")
        }
        op::METADATA => {
            w.string("metadata name")?;
            w.string_map("metadata")
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &str) -> Vec<u8> {
        let mut o = (v.len() as u32).to_le_bytes().to_vec();
        o.extend_from_slice(v.as_bytes());
        o
    }

    #[test]
    fn lengths_inside_the_record_pass_and_longer_ones_are_named() {
        let mut ch = vec![1, 0, 1, 0];
        ch.extend(s("/hubwatch/tip"));
        ch.extend(s("cdr"));
        let mut map = s("k");
        map.extend(s("v"));
        ch.extend((map.len() as u32).to_le_bytes());
        ch.extend(&map);
        assert_eq!(check_record(op::CHANNEL, &ch), Ok(()));
        // A topic length of 4 GiB − 1 (one flipped byte) is refused before anything reserves it.
        let mut bad = ch.clone();
        bad[7] = 0xff;
        assert_eq!(
            check_record(op::CHANNEL, &bad).unwrap_err(),
            "topic of 4278190093 bytes at offset 8 runs past the end of its 42-byte record"
        );
        let e = check_record(op::CHANNEL, &ch[..ch.len() - 1]).unwrap_err();
        assert!(e.starts_with("channel metadata of 10 bytes"), "{e}");
        assert!(check_record(op::METADATA, &[1, 0]).is_err());
        assert_eq!(check_record(op::MESSAGE, &[0; 22]), Ok(()));
        assert!(check_record(op::MESSAGE, &[0; 21]).is_err());
    }
}
