//! Genome BLOB encoding: the genes as little-endian IEEE-754 f64, 8 bytes each, in genome
//! order. Exact (every bit, NaN payloads and -0.0 included) and compact (321 genes = 2568
//! bytes, a third of a 17-digit JSON array); the stock `sqlite3` shell needs nothing special
//! to work with it (`length(genome) / 8` is P, `hex(genome)` shows it).

/// Encodes genes as little-endian f64 bytes.
pub fn encode(genes: &[f64]) -> Vec<u8> {
    let mut out = Vec::with_capacity(genes.len() * 8);
    for g in genes {
        out.extend_from_slice(&g.to_le_bytes());
    }
    out
}

/// Decodes little-endian f64 bytes; `None` when the length is not a multiple of 8.
pub fn decode(bytes: &[u8]) -> Option<Vec<f64>> {
    if !bytes.len().is_multiple_of(8) {
        return None;
    }
    Some(
        bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("chunks of 8")))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_bit_exact_including_signed_zero_and_nan_payloads() {
        let weird_nan = f64::from_bits(0x7ff8_0000_dead_beef);
        let genes = vec![0.1, -0.0, 1.0, -1.0, f64::MIN_POSITIVE, 1e-300, weird_nan];
        let bytes = encode(&genes);
        assert_eq!(bytes.len(), genes.len() * 8);
        let back = decode(&bytes).unwrap();
        let bits = |v: &[f64]| v.iter().map(|g| g.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&genes));
    }

    #[test]
    fn encoding_is_little_endian() {
        assert_eq!(encode(&[1.0]), vec![0, 0, 0, 0, 0, 0, 0xf0, 0x3f]);
    }

    #[test]
    fn a_length_that_is_not_a_multiple_of_8_is_rejected() {
        assert_eq!(decode(&[0u8; 12]), None);
        assert_eq!(decode(&[]), Some(vec![]));
    }
}
