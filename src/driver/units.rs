//! Units and shards: every render sums its image from [`UNITS`] fixed units, each summed
//! from zero and then added in unit order: blocks of passes for pt and bdpt (and veach's
//! direct pass, [`block_start`]), chain groups for the Metropolis modes. f64 addition is not
//! associative, so it is the units, not the threads or the shards, that fix the order of
//! every addition: a shard ([`Shard`], `--shard K/N`) runs a contiguous range of units and
//! keeps each unit's film apart, and `mlt merge` merges them into exactly the unsharded
//! image for any N from 1 to [`UNITS`].

use crate::error::InputError;
use std::ops::Range;

/// The number of units every render is summed from: pass blocks (pt, bdpt) or chain
/// groups (Metropolis modes: this many, or a few more in mmlt, which gives every depth
/// with chains at least one group of its own).
pub const UNITS: usize = 16;

/// Shard `k` of `n` (0-based, as Slurm's `SLURM_ARRAY_TASK_ID` with `--array=0-(N-1)`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub k: u32,
    pub n: u32,
}

impl Shard {
    /// Parse `K/N` with 0 <= K < N <= [`UNITS`].
    pub fn parse(s: &str) -> Result<Shard, InputError> {
        let bad = || {
            InputError::new(format!(
                "--shard must be K/N with 0 <= K < N <= {UNITS}, got '{s}'"
            ))
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (u32, u32) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || k >= n || n as usize > UNITS {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// This shard's units of `total`: the k-th of n contiguous ranges, sizes differing by at
    /// most one (a shard may get none when `total` < n).
    pub fn units(&self, total: usize) -> Range<usize> {
        let at = |k: u32| total * k as usize / self.n as usize;
        at(self.k)..at(self.k + 1)
    }
}

/// The units of a render: all of them, or a shard's.
pub fn unit_range(shard: Option<Shard>, total: usize) -> Range<usize> {
    shard.map_or(0..total, |s| s.units(total))
}

/// The first pass of block `j` of a render of `spp` passes: blocks [`UNITS`] in all,
/// block j = passes [start(j), start(j + 1)), start(j) = j spp / UNITS (empty blocks when
/// spp < UNITS).
pub fn block_start(j: usize, spp: u32) -> u32 {
    (j as u64 * spp as u64 / UNITS as u64) as u32
}

/// The block pass `p` of `spp` belongs to.
pub fn block_of(p: u32, spp: u32) -> usize {
    // The largest j with start(j) <= p.
    let mut j = ((p as u64 + 1) * UNITS as u64 / spp.max(1) as u64).min(UNITS as u64 - 1) as usize;
    while j > 0 && block_start(j, spp) > p {
        j -= 1;
    }
    while j + 1 < UNITS && block_start(j + 1, spp) <= p {
        j += 1;
    }
    j
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_the_units_once_in_order() {
        for n in 1..=UNITS as u32 {
            for total in [0, 1, 3, 15, 16, 17] {
                let mut next = 0;
                for k in 0..n {
                    let r = Shard { k, n }.units(total);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
    }

    #[test]
    fn blocks_partition_the_passes() {
        for spp in [1u32, 5, 15, 16, 17, 64, 1000, 1 << 30] {
            assert_eq!(block_start(0, spp), 0);
            assert_eq!(block_start(UNITS, spp), spp);
            for p in [0, spp / 3, spp / 2, spp - 1] {
                let j = block_of(p, spp);
                assert!(
                    block_start(j, spp) <= p && p < block_start(j + 1, spp),
                    "spp {spp} p {p}"
                );
            }
        }
    }

    #[test]
    fn parse_checks_the_range() {
        assert_eq!(Shard::parse("0/4").unwrap(), Shard { k: 0, n: 4 });
        assert_eq!(Shard::parse("15/16").unwrap(), Shard { k: 15, n: 16 });
        for bad in ["4/4", "0/0", "0/17", "a/2", "1", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }
}
