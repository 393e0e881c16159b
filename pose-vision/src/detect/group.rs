//! OpenCV's grouping of near-duplicate candidates (`filterTooCloseCandidates` of OpenCV 5.1's
//! `ArucoDetector`) and the order in which a group's members are read.
//!
//! One marker gives several candidates: its frame's outer border at each threshold window,
//! and inner borders of the frame's dark band. Candidates sorted by outline, largest first,
//! are grouped when their corners are closer than `min_marker_distance_rate` × the smaller
//! one's outline (root mean square over the best of the four cyclic matchings). As OpenCV
//! does, a pair joins the group one of them is in, and a pair already in two groups merges
//! nothing. A group is read from its largest member; if that is not a marker, the members
//! that differ from the last one kept by more than `min_group_distance` cells (OpenCV's
//! `closeContours`) are tried in turn, so that the same border traced at two windows is read
//! once ([`DetectorParams::min_group_distance`](super::DetectorParams::min_group_distance)).
//!
//! Not taken from OpenCV: its image-border gate runs on each candidate before grouping here
//! (module `quad`), where OpenCV drops a whole group whose largest member is too near the
//! border; and the containment hierarchy by which OpenCV may skip candidates surrounding a
//! marker already read is not kept, so such a candidate is read (it is no marker unless it
//! decodes as one).

use nalgebra::Vector2;

use super::quad::Candidate;

/// Cells across a 4 × 4 marker with its one-cell frame, for OpenCV's module size.
const CELLS_ACROSS: f64 = 6.0;

/// The grouping's reusable buffers.
#[derive(Debug, Default)]
pub(crate) struct Grouper {
    /// The group of each candidate, if it has one yet.
    group_of: Vec<Option<usize>>,
    /// Each group's members in candidate order; only the first `used` are this image's.
    members: Vec<Vec<usize>>,
    used: usize,
}

impl Grouper {
    /// Groups `candidates` (sorted by outline, largest first) and returns each group's reading
    /// order: its largest member, then its close contours. Groups come in the order of their
    /// first members' indices.
    pub(crate) fn reading_orders(
        &mut self,
        candidates: &[Candidate],
        distance_rate: f64,
        group_distance: f64,
    ) -> &[Vec<usize>] {
        let n = candidates.len();
        self.used = 0;
        self.group_of.clear();
        self.group_of.resize(n, None);
        for i in 0..n {
            let mut grouped = self.group_of[i].is_some();
            for j in i + 1..n {
                if !too_close(&candidates[i], &candidates[j], distance_rate) {
                    continue;
                }
                grouped = true;
                match (self.group_of[i], self.group_of[j]) {
                    (None, None) => {
                        let g = self.open(i);
                        self.join(g, j);
                    }
                    (Some(g), None) => self.join(g, j),
                    (None, Some(g)) => self.join(g, i),
                    (Some(_), Some(_)) => {}
                }
            }
            if !grouped {
                self.open(i);
            }
        }
        // A group opens at its smallest member (the `i` of its first pair, or `i` alone), so the
        // groups are already in the order of their first members.
        let groups = &mut self.members[..self.used];
        for members in groups.iter_mut() {
            members.sort_unstable();
            let mut kept = 0;
            for k in 1..members.len() {
                let (id, last) = (members[k], members[kept]);
                let module = f64::from(candidates[id].perimeter) / (4.0 * CELLS_ACROSS);
                if average_distance(&candidates[id].corners, &candidates[last].corners)
                    > group_distance * module
                {
                    kept += 1;
                    members[kept] = id;
                }
            }
            members.truncate(kept + 1);
        }
        groups
    }

    /// A new group holding `i`.
    fn open(&mut self, i: usize) -> usize {
        let g = self.used;
        if g == self.members.len() {
            self.members.push(Vec::new());
        }
        self.members[g].clear();
        self.used += 1;
        self.join(g, i);
        g
    }

    fn join(&mut self, g: usize, i: usize) {
        self.group_of[i] = Some(g);
        self.members[g].push(i);
    }
}

/// OpenCV's `getAverageDistance`: the root mean square distance of corresponding corners,
/// over the best of the four cyclic matchings.
fn average_distance(a: &[Vector2<f64>; 4], b: &[Vector2<f64>; 4]) -> f64 {
    (0..4)
        .map(|shift| {
            (0..4)
                .map(|k| (a[(k + shift) % 4] - b[k]).norm_squared())
                .sum::<f64>()
                / 4.0
        })
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

/// OpenCV's test of two candidates being one marker: their average distance below
/// `rate` × the smaller outline.
fn too_close(a: &Candidate, b: &Candidate, rate: f64) -> bool {
    let limit = rate * f64::from(a.perimeter.min(b.perimeter));
    // Cheap refusal first: if corner 0 of `a` is farther than 2·limit from every corner of
    // `b`, every matching's mean squared distance is above limit².
    if b.corners
        .iter()
        .all(|c| (a.corners[0] - c).norm_squared() > 4.0 * limit * limit)
    {
        return false;
    }
    average_distance(&a.corners, &b.corners) < limit
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, s: f64) -> Candidate {
        let v = |x: f64, y: f64| Vector2::new(x, y);
        Candidate {
            corners: [v(x, y), v(x + s, y), v(x + s, y + s), v(x, y + s)],
            perimeter: 4.0 * s as f32,
        }
    }

    fn orders(candidates: &[Candidate]) -> Vec<Vec<usize>> {
        Grouper::default()
            .reading_orders(candidates, 0.125, 0.21)
            .to_vec()
    }

    #[test]
    fn apart_candidates_are_groups_of_one() {
        let c = [square(0.0, 0.0, 60.0), square(100.0, 0.0, 40.0)];
        assert_eq!(orders(&c), [vec![0], vec![1]]);
    }

    #[test]
    fn a_frame_s_borders_are_one_group_and_a_duplicate_is_read_once() {
        // A 60 px frame: its outer border twice (two windows, 0.5 px apart: within 0.21 of its
        // 10 px cell), and an inner border 5 px in.
        let c = [
            square(0.0, 0.0, 60.0),
            square(0.5, 0.0, 60.0),
            square(5.0, 5.0, 50.0),
            square(200.0, 0.0, 30.0),
        ];
        assert_eq!(orders(&c), [vec![0, 2], vec![3]]);
    }

    #[test]
    fn a_close_contour_is_measured_from_the_last_one_kept() {
        // 3 px apart, one group; the cell is 10 px: 0.21 of it keeps each, 0.4 every other.
        let c: Vec<_> = (0..4)
            .map(|k| square(3.0 * f64::from(k), 0.0, 60.0))
            .collect();
        assert_eq!(orders(&c), [vec![0, 1, 2, 3]]);
        let loose = Grouper::default().reading_orders(&c, 0.125, 0.4).to_vec();
        assert_eq!(loose, [vec![0, 2]]);
    }

    #[test]
    fn two_groups_are_not_merged_by_a_pair_across_them() {
        // 0 ~ 2 and 1 ~ 3 open two groups; 2 ~ 3 is then a pair of grouped candidates, which
        // OpenCV leaves apart (a union–find would merge them).
        let v = |x: f64| Vector2::new(x, 0.0);
        let at = |x: f64, perimeter: f32| Candidate {
            corners: [v(x), v(x + 1.0), v(x + 2.0), v(x + 3.0)],
            perimeter,
        };
        // Limits: 0.125 × 80 = 10 px; 0 ~ 2 and 2 ~ 3 and 3 ~ 1 are 9 px apart.
        let c = [
            at(0.0, 100.0),
            at(27.0, 90.0),
            at(9.0, 80.0),
            at(18.0, 80.0),
        ];
        assert!(too_close(&c[0], &c[2], 0.125) && too_close(&c[1], &c[3], 0.125));
        assert!(too_close(&c[2], &c[3], 0.125) && !too_close(&c[0], &c[1], 0.125));
        assert_eq!(orders(&c).len(), 2);
    }

    #[test]
    fn the_average_distance_takes_the_best_cyclic_matching() {
        let a = square(0.0, 0.0, 10.0);
        let mut b = a.clone();
        b.corners.rotate_left(1);
        assert_eq!(average_distance(&a.corners, &b.corners), 0.0);
        let shifted = square(3.0, 4.0, 10.0);
        assert!((average_distance(&a.corners, &shifted.corners) - 5.0).abs() < 1e-12);
    }
}
