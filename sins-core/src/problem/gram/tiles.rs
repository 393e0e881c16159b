//! [`TileList`]: a scattered set of entries of a block's `ZᵀZ`, packed into the kernel's
//! `MR × NR` tiles.
//!
//! Where a polynomial library's Gram entries repeat moments ([`super::shared`]), only one entry
//! per moment is summed, and those entries lie scattered over the triangle. Each entry is a pair
//! (held, streamed) of columns: the kernel's tile keeps `MR` held columns' rows in registers and
//! streams `NR` columns past them. Packing gathers held columns whose partner sets overlap most
//! into one tile row, so few of a tile's multiply–adds go to entries nobody needs.

/// Largest tile side any kernel uses (AVX-512's 5 × 5 fits).
pub(super) const MAX_SIDE: usize = 8;

/// One tile: the `MR` held and `NR` streamed columns (unused places repeat a real column) and
/// which of the `MR × NR` products are wanted (bit `r·MAX_SIDE + c`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Tile {
    pub held: [usize; MAX_SIDE],
    pub streamed: [usize; MAX_SIDE],
    pub wanted: u64,
}

impl Tile {
    /// Whether the product of held place `r` and streamed place `c` is wanted.
    pub fn wants(&self, r: usize, c: usize) -> bool {
        self.wanted >> (r * MAX_SIDE + c) & 1 == 1
    }
}

/// Tiles of one shape covering a set of wanted entries, each exactly once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct TileList {
    shape: (usize, usize),
    tiles: Vec<Tile>,
}

impl TileList {
    /// Packs `pairs` (held column, streamed column; no pair twice) into tiles of `mr` held by
    /// `nr` streamed columns. Deterministic: the same pairs give the same tiles.
    ///
    /// Greedy: a tile row starts from the held column with most partners left and adds the
    /// held columns that bring fewest new partners (ties: more partners, then lower index);
    /// the union of their partners is cut into runs of `nr`.
    pub fn pack(pairs: &[(usize, usize)], (mr, nr): (usize, usize)) -> Self {
        assert!((1..=MAX_SIDE).contains(&mr) && (1..=MAX_SIDE).contains(&nr));
        let columns = pairs.iter().map(|&(h, s)| h.max(s) + 1).max().unwrap_or(0);
        let words = columns.div_ceil(64);
        // Each held column's partners, as bits: row k of `sets` (`words` words) for `held[k]`.
        let mut held: Vec<usize> = Vec::new();
        let mut sets: Vec<u64> = Vec::new();
        let mut slot = vec![usize::MAX; columns];
        for &(h, streamed) in pairs {
            if slot[h] == usize::MAX {
                slot[h] = held.len();
                held.push(h);
                sets.resize(sets.len() + words, 0);
            }
            let set = &mut sets[slot[h] * words..][..words];
            let (word, bit) = (streamed / 64, 1u64 << (streamed % 64));
            assert!(set[word] & bit == 0, "pair ({h}, {streamed}) twice");
            set[word] |= bit;
        }
        let set = |k: usize| &sets[k * words..][..words];
        let count: Vec<usize> = (0..held.len())
            .map(|k| set(k).iter().map(|w| w.count_ones() as usize).sum())
            .collect();
        let mut left: Vec<usize> = (0..held.len()).collect();
        let mut union = vec![0u64; words];
        let mut tiles = Vec::new();
        while !left.is_empty() {
            // The group starts from the most partners (ties: lower index).
            let first = (0..left.len())
                .min_by_key(|&a| (usize::MAX - count[left[a]], held[left[a]]))
                .expect("not empty");
            let mut group = vec![left.swap_remove(first)];
            union.copy_from_slice(set(group[0]));
            while group.len() < mr && !left.is_empty() {
                let best = (0..left.len())
                    .min_by_key(|&a| {
                        let k = left[a];
                        let new: usize = set(k)
                            .iter()
                            .zip(&union)
                            .map(|(s, u)| (s & !u).count_ones() as usize)
                            .sum();
                        (new, usize::MAX - count[k], held[k])
                    })
                    .expect("not empty");
                let next = left.swap_remove(best);
                union.iter_mut().zip(set(next)).for_each(|(u, s)| *u |= s);
                group.push(next);
            }
            let streamed: Vec<usize> = (0..columns)
                .filter(|&j| union[j / 64] >> (j % 64) & 1 == 1)
                .collect();
            for run in streamed.chunks(nr) {
                let mut tile = Tile {
                    held: [held[group[group.len() - 1]]; MAX_SIDE],
                    streamed: [run[run.len() - 1]; MAX_SIDE],
                    wanted: 0,
                };
                tile.streamed[..run.len()].copy_from_slice(run);
                for (r, &k) in group.iter().enumerate() {
                    tile.held[r] = held[k];
                    for (c, &j) in run.iter().enumerate() {
                        if set(k)[j / 64] >> (j % 64) & 1 == 1 {
                            tile.wanted |= 1 << (r * MAX_SIDE + c);
                        }
                    }
                }
                tiles.push(tile);
            }
        }
        Self {
            shape: (mr, nr),
            tiles,
        }
    }

    /// The `(MR, NR)` the tiles were packed for.
    pub fn shape(&self) -> (usize, usize) {
        self.shape
    }

    pub fn tiles(&self) -> &[Tile] {
        &self.tiles
    }

    /// Multiply–adds per row the tiles cost (`MR·NR` each).
    #[cfg(test)]
    pub fn slots(&self) -> usize {
        self.tiles.len() * self.shape.0 * self.shape.1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pair_is_wanted_exactly_once_and_nothing_else() {
        // A staircase (held i with streamed j ≥ i) and a few scattered pairs.
        let mut pairs: Vec<(usize, usize)> =
            (0..9).flat_map(|i| (i..9).map(move |j| (i, j))).collect();
        pairs.extend([(20, 3), (21, 0), (20, 21)]);
        for shape in [(1, 1), (2, 2), (3, 4), (5, 5), (8, 8)] {
            let list = TileList::pack(&pairs, shape);
            let mut seen = Vec::new();
            for tile in list.tiles() {
                for r in 0..shape.0 {
                    for c in 0..shape.1 {
                        if tile.wants(r, c) {
                            seen.push((tile.held[r], tile.streamed[c]));
                        }
                    }
                }
                // Nothing wanted outside the shape.
                for r in 0..MAX_SIDE {
                    for c in 0..MAX_SIDE {
                        assert!(!tile.wants(r, c) || (r < shape.0 && c < shape.1));
                    }
                }
            }
            seen.sort_unstable();
            let mut expected = pairs.clone();
            expected.sort_unstable();
            assert_eq!(seen, expected, "shape {shape:?}");
            assert_eq!(TileList::pack(&pairs, shape), list, "deterministic");
        }
    }

    #[test]
    fn nested_partner_sets_pack_densely() {
        // Held columns 0..6 each with the partners 10..10+k: three by three, the unions are the
        // largest set of each three, so a 3 × 4 packing wastes only the runs' ragged ends.
        let pairs: Vec<(usize, usize)> = (0..6)
            .flat_map(|k| (10..11 + 2 * k).map(move |j| (k, j)))
            .collect();
        let list = TileList::pack(&pairs, (3, 4));
        // Groups {5, 4, 3} (11 partners: 3 runs) and {2, 1, 0} (5: 2 runs).
        assert_eq!(list.tiles().len(), 5);
        assert!(
            pairs.len() * 10 >= list.slots() * 6,
            "{} of {}",
            pairs.len(),
            list.slots()
        );
    }
}
