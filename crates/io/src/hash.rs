//! FNV-1a, 64 bits: the one content hash of carve's files (checksums of the bed cache,
//! restart, checkpoint and run-cache files, cache keys, sweep point ids). Small, fixed
//! constants, the same on every machine, Rust version and run (unlike std's randomly
//! keyed `Hash`); not for anything an adversary chooses.

/// FNV-1a 64's offset basis: the hash of no bytes, where [`fnv1a64_extend`] starts.
pub const FNV1A64_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

const PRIME: u64 = 0x0000_0100_0000_01b3;

/// FNV-1a 64 of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    fnv1a64_extend(FNV1A64_OFFSET, bytes)
}

/// FNV-1a 64 continued over `bytes` from the hash `h` of what came before, so that
/// several pieces hash as their concatenation.
pub fn fnv1a64_extend(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(PRIME);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_vectors_and_pieces_hash_as_their_concatenation() {
        // The FNV authors' published test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
        assert_eq!(fnv1a64_extend(fnv1a64(b"foo"), b"bar"), fnv1a64(b"foobar"));
    }
}
