//! What every shaketray fuzz target shares: [`Bytes`], the decoder that turns the fuzzer's
//! bytes into values, and [`replay`], which feeds the inputs saved under a crate's
//! `tests/fuzz_regressions/<target>/` through a target's checks in plain `cargo test`.
//!
//! The kernel's targets (`kernel/fuzz/`, replayed by `kernel/tests/fuzz_regressions.rs`)
//! and the C ABI's (`ffi/fuzz/`, replayed by `ffi/tests/fuzz_regressions.rs`) each pass
//! their own table of special values, so a saved input keeps decoding to the program it
//! was found as.

use std::path::{Path, PathBuf};

/// Reads the fuzzer's bytes; past the end every read is zero.
#[derive(Debug)]
pub struct Bytes<'a> {
    data: &'a [u8],
    at: usize,
    specials: &'static [f64],
}

impl<'a> Bytes<'a> {
    /// A decoder of `data` whose [`f64_near`](Self::f64_near) picks special values from
    /// `specials` (not empty).
    pub fn new(data: &'a [u8], specials: &'static [f64]) -> Self {
        assert!(!specials.is_empty(), "the table of special values is empty");
        Bytes {
            data,
            at: 0,
            specials,
        }
    }
    /// The bytes not read yet.
    pub fn rest(&self) -> &'a [u8] {
        &self.data[self.at.min(self.data.len())..]
    }
    pub fn is_empty(&self) -> bool {
        self.at >= self.data.len()
    }
    pub fn u8(&mut self) -> u8 {
        let b = self.data.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }
    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    pub fn u64(&mut self) -> u64 {
        let mut b = [0u8; 8];
        for x in b.iter_mut() {
            *x = self.u8();
        }
        u64::from_le_bytes(b)
    }
    pub fn bool(&mut self) -> bool {
        self.u8() & 1 == 1
    }
    /// Uniform in [0, 1].
    pub fn unit(&mut self) -> f64 {
        self.u16() as f64 / 65535.0
    }
    /// Log-uniform in [lo, hi].
    pub fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        let u = self.unit();
        (lo.ln() + u * (hi.ln() - lo.ln())).exp()
    }
    /// A value of the table of special values.
    pub fn special(&mut self) -> f64 {
        self.specials[self.u8() as usize % self.specials.len()]
    }
    /// Any f64, the interesting ones likely: raw bits, a special value, `near` scaled by a
    /// power of two, `near` moved by a few ulps, or `near` itself.
    pub fn f64_near(&mut self, near: f64) -> f64 {
        match self.u8() % 5 {
            0 => f64::from_bits(self.u64()),
            1 => self.special(),
            2 => near * (self.u8() as i8 as f64 / 8.0).exp2(),
            3 => nudge(near, self.u8() as i8 as i64),
            _ => near,
        }
    }
}

/// `x` moved by `ulps` representable values (along the bit pattern, which is monotone for
/// each sign).
pub fn nudge(x: f64, ulps: i64) -> f64 {
    f64::from_bits((x.to_bits() as i64).wrapping_add(ulps) as u64)
}

/// Feeds `check` the trivial inputs (every target must take them), then each file under
/// `crate_dir/tests/fuzz_regressions/<target>/` in name order (dot files skipped). Call it
/// with `env!("CARGO_MANIFEST_DIR")`.
pub fn replay(crate_dir: &str, target: &str, check: fn(&[u8])) {
    let dir: PathBuf = Path::new(crate_dir)
        .join("tests/fuzz_regressions")
        .join(target);
    let mut inputs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|path| {
            path.is_file() && !path.file_name().unwrap().to_string_lossy().starts_with('.')
        })
        .collect();
    inputs.sort();
    assert!(!inputs.is_empty(), "no saved inputs in {}", dir.display());
    for trivial in [&[][..], &[0; 64][..], &[0xff; 64][..]] {
        check(trivial);
    }
    for path in inputs {
        let data = std::fs::read(&path).unwrap();
        eprintln!("{target}: {}", path.display());
        check(&data);
    }
}

#[cfg(test)]
mod tests {
    use super::{nudge, Bytes};

    static SPECIALS: [f64; 2] = [7.0, -3.0];

    #[test]
    fn reads_are_little_endian_and_zero_past_the_end() {
        let mut b = Bytes::new(&[1, 2, 3, 4, 5], &SPECIALS);
        assert_eq!(b.u16(), 0x0201);
        assert_eq!(b.u32(), 0x0000_0504 << 8 | 3);
        assert!(b.is_empty());
        assert_eq!((b.u8(), b.u64()), (0, 0));
        assert_eq!(b.rest(), &[] as &[u8]);
    }

    #[test]
    fn f64_near_takes_each_of_its_five_branches() {
        let near = 2.5;
        // 1: a special; 2: scaled by 2^(8/8); 3: 3 ulps up; 4: near; 0: raw bits.
        let mut b = Bytes::new(
            &[1, 1, 2, 8, 3, 3, 4, 0, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f],
            &SPECIALS,
        );
        assert_eq!(b.f64_near(near), -3.0);
        assert_eq!(b.f64_near(near), 5.0);
        assert_eq!(b.f64_near(near), nudge(near, 3));
        assert_eq!(b.f64_near(near), near);
        assert_eq!(b.f64_near(near), 1.0);
        assert_eq!(nudge(1.0, 1), 1.0 + f64::EPSILON);
    }
}
