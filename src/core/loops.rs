//! Self-intersections of the cable (loops) and their tracking over time.
//!
//! The cable folds past itself (paper Sec. II.B): every crossing of two non-adjacent
//! segments closes a loop, the stretch of cable between the two crossing parameters
//! `s_start < s_end`.  Detection never costs O(N^2):
//!
//! * the polyline is split into maximal x-monotone chains; a chain is the graph of a
//!   function of x and cannot cross itself, so only pairs of chains whose bounding boxes
//!   overlap are examined, each by a merge walk along x in O(len1 + len2).  A nearly straight
//!   cable is one chain: O(N) with a tiny constant;
//! * when the cable is wrinkled into many chains (more than [`MAX_CHAINS`]), a uniform grid
//!   (spatial hash) whose cell size follows the mean segment length is used instead:
//!   O(N + pairs sharing a grid cell).
//!
//! All buffers are reused: nothing is allocated per step once they have reached their size.
//! Tracking matches each crossing to the nearest crossing of the previous step in
//! `(s_start, s_end)`; an unmatched new crossing is a loop that formed, an unmatched old one
//! a loop that closed.

use serde::{Deserialize, Serialize};

use crate::model::V2;

/// One crossing of segment `seg_a` with segment `seg_b` (`seg_a + 1 < seg_b`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Crossing {
    /// First segment (cell) index.
    pub seg_a: usize,
    /// Second segment (cell) index.
    pub seg_b: usize,
    /// Material coordinate of the crossing on the first strand.
    pub s_start: f64,
    /// Material coordinate of the crossing on the second strand.
    pub s_end: f64,
    /// Crossing point.
    pub position: [f64; 2],
}

/// A maximal run of segments along which x never changes direction.
#[derive(Debug, Clone, Copy)]
struct Chain {
    first: usize,
    last: usize,
    increasing: bool,
    xmin: f64,
    xmax: f64,
    ymin: f64,
    ymax: f64,
}

impl Chain {
    /// Segments `first..=last` of `pts` going the way of `dir`, with the x range of their
    /// points: those at the two ends, x being monotone along the chain.  The y range is
    /// unknown (the whole line) until [`CrossingFinder::fill_y_ranges`].
    fn new(pts: &[V2], first: usize, last: usize, dir: i8) -> Self {
        let (x0, x1) = (pts[first].x, pts[last + 1].x);
        let (xmin, xmax) = if dir >= 0 { (x0, x1) } else { (x1, x0) };
        Chain { first, last, increasing: dir >= 0, xmin, xmax, ymin: f64::NEG_INFINITY, ymax: f64::INFINITY }
    }
}

/// Segments the chain split checks at once: a fixed length the compiler unrolls into
/// branch-free vector compares; short against the chains of hundreds of segments of a
/// smooth cable, long enough to make the per-block branch cheap.
const SPLIT_BLOCK: usize = 16;

/// Whether the block `p` (`SPLIT_BLOCK + 1` points) may turn against `dir` or hold a
/// coordinate that is not finite: false proves that it does neither, except that an x may
/// be infinite (see [`CrossingFinder::build_chains`]).
///
/// Each point is scaled by `(dir, 0)`: x becomes `dir * x` (exact), y becomes `y * 0`,
/// a signed zero, or NaN exactly when y is not finite.  A segment turns against `dir`
/// when the scaled x decreases along it, and `!(a <= b)` is true for a decrease as well as
/// for a NaN on either side, in both lanes at once.
// The negated compare is the point: it is true where either side is NaN.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
#[inline]
fn suspect(p: &[V2], dir: i8) -> bool {
    let p: &[V2; SPLIT_BLOCK + 1] = p.try_into().expect("a whole block");
    let w = V2::new(f64::from(dir), 0.0);
    let c: [V2; SPLIT_BLOCK + 1] = std::array::from_fn(|i| p[i].component_mul(&w));
    let mut any = [false; 2];
    for k in 0..SPLIT_BLOCK {
        for l in 0..2 {
            any[l] |= !(c[k][l] <= c[k + 1][l]);
        }
    }
    any[0] | any[1]
}

/// The first `i` in `0..n` for which `below(i)` is false, `below` being true on a prefix.
#[inline]
fn first_not(n: usize, below: impl Fn(usize) -> bool) -> usize {
    let (mut lo, mut hi) = (0, n);
    while lo < hi {
        let m = lo + (hi - lo) / 2;
        if below(m) {
            lo = m + 1;
        } else {
            hi = m;
        }
    }
    lo
}

/// Above this many x-monotone chains the grid search is used.
pub const MAX_CHAINS: usize = 48;

/// Which search a call used (for tests and cost counters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// Chosen from the number of chains.
    Auto,
    /// x-monotone chains.
    Chains,
    /// Uniform grid.
    Grid,
}

/// Finds every crossing of non-adjacent segments of a polyline.
#[derive(Debug, Default, Clone)]
pub struct CrossingFinder {
    cell_start: Vec<u32>,
    entries: Vec<(u32, u32)>, // (grid cell, segment)
    sorted: Vec<u32>,
    fill: Vec<u32>,
    chains: Vec<Chain>,
    /// Crossings found by the last call.
    crossings: Vec<Crossing>,
    /// Segment pairs tested exactly by the last call (a cost counter).
    pairs_tested: usize,
}

#[inline]
fn cross(a: V2, b: V2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Intersection parameters `(u, v)` in `[0,1]^2` of segments `p0 p1` and `q0 q1`, if they
/// properly intersect (parallel overlapping segments are not counted: measure zero).
#[inline]
pub fn segment_intersection(p0: V2, p1: V2, q0: V2, q1: V2) -> Option<(f64, f64)> {
    let r = p1 - p0;
    let s = q1 - q0;
    let den = cross(r, s);
    if den == 0.0 {
        return None;
    }
    let qp = q0 - p0;
    let u = cross(qp, s) / den;
    let v = cross(qp, r) / den;
    // Half-open on the upper end so a crossing exactly at a shared vertex counts once.
    if (0.0..1.0).contains(&u) && (0.0..1.0).contains(&v) {
        Some((u, v))
    } else {
        None
    }
}

impl CrossingFinder {
    /// Crossings found by the last call.
    pub fn crossings(&self) -> &[Crossing] {
        &self.crossings
    }

    /// Segment pairs tested exactly by the last call (a cost counter).
    pub fn pairs_tested(&self) -> usize {
        self.pairs_tested
    }

    /// Finds all crossings of the polyline `pts` (node `i` at material coordinate `i * ds`).
    pub fn find(&mut self, pts: &[V2], ds: f64) -> &[Crossing] {
        self.find_with(pts, ds, Strategy::Auto)
    }

    /// [`Self::find`] with a forced strategy (both give the same crossings).
    pub fn find_with(&mut self, pts: &[V2], ds: f64, strategy: Strategy) -> &[Crossing] {
        self.crossings.clear();
        self.pairs_tested = 0;
        let nseg = pts.len().saturating_sub(1);
        // The chains are split for every strategy: the split is also the check that every
        // point is finite.
        if nseg < 3 || !self.build_chains(pts) {
            return &self.crossings;
        }
        let use_chains = match strategy {
            Strategy::Chains => true,
            Strategy::Grid => false,
            Strategy::Auto => self.chains.len() <= MAX_CHAINS,
        };
        if use_chains {
            self.chain_pairs(pts, ds);
        } else {
            self.grid_search(pts, ds);
        }
        self.crossings.sort_by(|p, q| p.s_start.total_cmp(&q.s_start).then(p.s_end.total_cmp(&q.s_end)));
        &self.crossings
    }

    /// Splits the polyline into maximal x-monotone chains with their x ranges; false if a
    /// point is not finite (the chains are then meaningless).
    ///
    /// A chain takes its direction from its first segment with `dx != 0` (a vertical start
    /// joins either direction) and ends before the first segment going the other way.  The
    /// split skips whole blocks that [`suspect`] clears, and goes segment by segment through
    /// the others, checking their points for finiteness there.  A cleared block can still
    /// hold an infinite x, but x is ordered along its chain (no NaN, no turn), so an
    /// infinite x makes the x at one end of the chain infinite: checking the chains' end
    /// points completes the check of every point.
    fn build_chains(&mut self, pts: &[V2]) -> bool {
        self.chains.clear();
        let finite = |p: &V2| p.x.is_finite() && p.y.is_finite();
        let nseg = pts.len() - 1;
        if !finite(&pts[0]) {
            return false;
        }
        let (mut first, mut dir) = (0usize, 0i8);
        let mut k = 0;
        while k < nseg {
            let end = (k + SPLIT_BLOCK).min(nseg);
            if dir != 0 && end - k == SPLIT_BLOCK && !suspect(&pts[k..=end], dir) {
                k = end;
                continue;
            }
            for j in k..end {
                if !finite(&pts[j + 1]) {
                    return false;
                }
                let dx = pts[j + 1].x - pts[j].x;
                let d = if dx > 0.0 {
                    1
                } else if dx < 0.0 {
                    -1
                } else {
                    0
                };
                if dir == 0 {
                    dir = d;
                } else if d != 0 && d != dir {
                    self.chains.push(Chain::new(pts, first, j - 1, dir));
                    (first, dir) = (j, d);
                }
            }
            k = end;
        }
        self.chains.push(Chain::new(pts, first, nseg - 1, dir));
        self.chains.iter().all(|c| c.xmin.is_finite() && c.xmax.is_finite())
    }

    /// The y range of every chain: a fold over its points by compare-select (equal in
    /// value to `f64::min`/`max` on the finite points there are by now, without their NaN
    /// handling), two points at a time so that no compare waits on the previous one.
    fn fill_y_ranges(&mut self, pts: &[V2]) {
        let min =
            |a: V2, b: V2| V2::new(if b.x < a.x { b.x } else { a.x }, if b.y < a.y { b.y } else { a.y });
        let max =
            |a: V2, b: V2| V2::new(if b.x > a.x { b.x } else { a.x }, if b.y > a.y { b.y } else { a.y });
        for c in &mut self.chains {
            let p = &pts[c.first..=c.last + 1];
            let (mut lo, mut hi) = ([p[0]; 2], [p[0]; 2]);
            let pairs = p.chunks_exact(2);
            let rest = pairs.remainder();
            for q in pairs {
                (lo[0], lo[1]) = (min(lo[0], q[0]), min(lo[1], q[1]));
                (hi[0], hi[1]) = (max(hi[0], q[0]), max(hi[1], q[1]));
            }
            for q in rest {
                (lo[0], hi[0]) = (min(lo[0], *q), max(hi[0], *q));
            }
            (c.ymin, c.ymax) = (min(lo[0], lo[1]).y, max(hi[0], hi[1]).y);
        }
    }

    /// Tests every pair of chains whose boxes overlap by a merge walk along x.
    fn chain_pairs(&mut self, pts: &[V2], ds: f64) {
        let nc = self.chains.len();
        // Neighbouring chains share a node, so their boxes always overlap: the y ranges
        // only serve pairs further apart, which a cable of one or two chains (the common
        // case) does not have.
        if nc > 2 {
            self.fill_y_ranges(pts);
        }
        for c1 in 0..nc {
            for c2 in c1 + 1..nc {
                let (a, b) = (self.chains[c1], self.chains[c2]);
                if c2 > c1 + 1 && (a.xmax < b.xmin || b.xmax < a.xmin || a.ymax < b.ymin || b.ymax < a.ymin) {
                    continue;
                }
                // Segment indices of each chain in increasing x.
                let seg = |c: &Chain, i: usize| if c.increasing { c.first + i } else { c.last - i };
                let (na, nb) = (a.last - a.first + 1, b.last - b.first + 1);
                // x range of segment k of chain c: x is monotone along the chain.
                let xr = |c: &Chain, k: usize| {
                    let (p, q) = (pts[k].x, pts[k + 1].x);
                    if c.increasing {
                        (p, q)
                    } else {
                        (q, p)
                    }
                };
                // A segment ending left of the other chain's box overlaps none of its
                // segments, and the walk steps over it without a test (its right end is
                // below every right end of the other chain).  Right ends are sorted along
                // the walk, so these segments are a prefix of each chain: start past them.
                // (Adjacent chains share a node, so their boxes always overlap, but their
                // segments overlap in x only near the turn between them.)
                let skip = |c: &Chain, n: usize, left: f64| first_not(n, |i| xr(c, seg(c, i)).1 < left);
                let (mut i, mut j) = (skip(&a, na, b.xmin), skip(&b, nb, a.xmin));
                while i < na && j < nb {
                    let (sa, sb) = (seg(&a, i), seg(&b, j));
                    let (a0, a1) = xr(&a, sa);
                    let (b0, b1) = xr(&b, sb);
                    // Past the other chain's box: every later segment starts right of all of
                    // that chain's segments, so no later pair overlaps (nor ties) in x.
                    if a0 > b.xmax || b0 > a.xmax {
                        break;
                    }
                    if a0 <= b1 && b0 <= a1 {
                        self.test_pair(pts, ds, sa.min(sb), sa.max(sb));
                    }
                    if a1 < b1 {
                        i += 1;
                    } else if b1 < a1 {
                        j += 1;
                    } else {
                        // Both end at the same x: the next segments of either may still
                        // overlap the current one of the other only at that point; advance
                        // both after testing the two cross pairs.
                        if i + 1 < na {
                            let n = seg(&a, i + 1);
                            let (n0, _) = xr(&a, n);
                            if n0 <= b1 {
                                self.test_pair(pts, ds, n.min(sb), n.max(sb));
                            }
                        }
                        if j + 1 < nb {
                            let n = seg(&b, j + 1);
                            let (n0, _) = xr(&b, n);
                            if n0 <= a1 {
                                self.test_pair(pts, ds, n.min(sa), n.max(sa));
                            }
                        }
                        i += 1;
                        j += 1;
                    }
                }
            }
        }
    }

    /// Exact test of segments a < b (skipping neighbours), recording a crossing.
    ///
    /// Inlined into the walks, which call it for every pair overlapping in x, most of them
    /// apart in y; the exact test behind the y check is rare and kept out of line.
    #[inline(always)]
    fn test_pair(&mut self, pts: &[V2], ds: f64, a: usize, b: usize) {
        if b <= a + 1 {
            return;
        }
        // y ranges by compare-select (the points are finite: checked by the split).
        let yr = |k: usize| {
            let (p, q) = (pts[k].y, pts[k + 1].y);
            if q < p {
                (q, p)
            } else {
                (p, q)
            }
        };
        let ((p0, p1), (q0, q1)) = (yr(a), yr(b));
        if p1 < q0 || q1 < p0 {
            return;
        }
        self.pairs_tested += 1;
        self.intersect(pts, ds, a, b);
    }

    /// The exact test of [`Self::test_pair`].
    #[inline(never)]
    fn intersect(&mut self, pts: &[V2], ds: f64, a: usize, b: usize) {
        let (p0, p1, q0, q1) = (pts[a], pts[a + 1], pts[b], pts[b + 1]);
        if let Some((u, v)) = segment_intersection(p0, p1, q0, q1) {
            let x = p0 + (p1 - p0) * u;
            self.crossings.push(Crossing {
                seg_a: a,
                seg_b: b,
                s_start: (a as f64 + u) * ds,
                s_end: (b as f64 + v) * ds,
                position: [x.x, x.y],
            });
        }
    }

    /// The uniform-grid search (many chains).
    fn grid_search(&mut self, pts: &[V2], ds: f64) {
        let nseg = pts.len() - 1;
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        let mut total_len = 0.0;
        for (k, p) in pts.iter().enumerate() {
            xmin = xmin.min(p.x);
            xmax = xmax.max(p.x);
            ymin = ymin.min(p.y);
            ymax = ymax.max(p.y);
            if k > 0 {
                total_len += (p - pts[k - 1]).norm();
            }
        }
        let w = (xmax - xmin).max(1e-300);
        let h = (ymax - ymin).max(1e-300);
        // Cell size: the mean segment length, but never more than ~4 cells per segment in
        // total (keeps memory O(N) when the cable is stretched across a large box).
        let mut cell = (total_len / nseg as f64).max(1e-300);
        let max_cells = 4.0 * nseg as f64;
        if (w / cell + 1.0) * (h / cell + 1.0) > max_cells {
            cell = ((w * h) / max_cells).sqrt().max(w / max_cells).max(h / max_cells);
        }
        let nx = ((w / cell).floor() as usize + 1).min(1 << 20);
        let ny = ((h / cell).floor() as usize + 1).min(1 << 20);
        let ncell = nx * ny;
        let cx = |x: f64| (((x - xmin) / cell) as usize).min(nx - 1);
        let cy = |y: f64| (((y - ymin) / cell) as usize).min(ny - 1);

        // Bin every segment into the cells its bounding box covers (counting sort).
        self.entries.clear();
        for k in 0..nseg {
            let (a, b) = (pts[k], pts[k + 1]);
            let (i0, i1) = (cx(a.x.min(b.x)), cx(a.x.max(b.x)));
            let (j0, j1) = (cy(a.y.min(b.y)), cy(a.y.max(b.y)));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    self.entries.push(((j * nx + i) as u32, k as u32));
                }
            }
        }
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for &(c, _) in &self.entries {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        self.sorted.resize(self.entries.len(), 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.cell_start[..ncell]);
        for &(c, k) in &self.entries {
            let slot = &mut self.fill[c as usize];
            self.sorted[*slot as usize] = k;
            *slot += 1;
        }
        // Test pairs inside each cell.  A pair sharing several cells is reported only from
        // the cell holding the lower-left corner of the overlap of the two bounding boxes.
        for c in 0..ncell {
            let (lo, hi) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
            if hi - lo < 2 {
                continue;
            }
            for ia in lo..hi {
                let a = self.sorted[ia] as usize;
                for ib in ia + 1..hi {
                    let b = self.sorted[ib] as usize;
                    let (a, b) = if a < b { (a, b) } else { (b, a) };
                    if b <= a + 1 {
                        continue;
                    }
                    let (p0, p1, q0, q1) = (pts[a], pts[a + 1], pts[b], pts[b + 1]);
                    let ox = p0.x.min(p1.x).max(q0.x.min(q1.x));
                    let oy = p0.y.min(p1.y).max(q0.y.min(q1.y));
                    if ox > p0.x.max(p1.x).min(q0.x.max(q1.x)) || oy > p0.y.max(p1.y).min(q0.y.max(q1.y)) {
                        continue;
                    }
                    if cy(oy) * nx + cx(ox) != c {
                        continue;
                    }
                    self.test_pair(pts, ds, a, b);
                }
            }
        }
    }
}

/// Whether a loop event marks the birth or the end of a loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoopEventKind {
    /// A new crossing appeared.
    Formed,
    /// A crossing disappeared.
    Closed,
}

/// A loop forming or closing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoopEvent {
    /// Formed or closed.
    pub kind: LoopEventKind,
    /// Loop identifier, unique within a run (in order of formation).
    pub id: u32,
    /// Step at which the event was detected.
    pub step: u64,
    /// Simulation time of that step.
    pub time: f64,
    /// Material range of the loop (at formation, or last seen when closing).
    pub s_start: f64,
    /// End of the material range.
    pub s_end: f64,
    /// Crossing point.
    pub position: [f64; 2],
    /// Loops present after this event's step.
    pub loops_now: usize,
}

/// The life of one loop, for summaries.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoopRecord {
    /// Loop identifier.
    pub id: u32,
    /// Step at which it formed.
    pub formed_step: u64,
    /// Time at which it formed.
    pub formed_time: f64,
    /// Step at which it closed (`None`: still open at the end of the run).
    pub closed_step: Option<u64>,
    /// Time at which it closed.
    pub closed_time: Option<f64>,
    /// Material range at formation.
    pub s_start: f64,
    /// End of the material range at formation.
    pub s_end: f64,
    /// Crossing point at formation.
    pub position: [f64; 2],
    /// Largest material length `s_end - s_start` over its life.
    pub max_s_length: f64,
    /// Largest enclosed area over its life.
    pub max_area: f64,
    /// Smallest stretch inside the loop over its life.
    pub min_stretch: f64,
    /// A loop present when this one formed whose material range overlapped this one's (the
    /// first such, in the order the tracker holds them): the cable crossed itself again
    /// within a loop it had already closed, or beside one sharing its strands.  `None`: a
    /// distinct loop, its material range clear of every other crossing present.  Counting
    /// crossings counts every such re-crossing; counting the `None`s counts the tangles.
    #[serde(default)]
    pub parent: Option<u32>,
}

impl LoopRecord {
    /// Whether the loop formed clear of every other crossing present (a distinct loop).
    pub fn distinct(&self) -> bool {
        self.parent.is_none()
    }
}

#[derive(Debug, Clone, Copy)]
struct Live {
    id: u32,
    c: Crossing,
}

/// Tracks loops from step to step and keeps their records.
#[derive(Debug, Clone, Default)]
pub struct LoopTracker {
    finder: CrossingFinder,
    live: Vec<Live>,
    next_live: Vec<Live>,
    taken: Vec<bool>,
    next_id: u32,
    /// Events of the last update.
    events: Vec<LoopEvent>,
    /// Records of every loop so far, indexed by id.
    records: Vec<LoopRecord>,
}

/// Shoelace area of the closed polygon crossing -> nodes -> crossing.
fn loop_area(pts: &[V2], c: &Crossing) -> f64 {
    let x = V2::new(c.position[0], c.position[1]);
    let mut prev = x;
    let mut twice = 0.0;
    for p in &pts[c.seg_a + 1..=c.seg_b] {
        twice += cross(prev, *p);
        prev = *p;
    }
    twice += cross(prev, x);
    0.5 * twice.abs()
}

/// What a [`LoopTracker`] carries from step to step (its search buffers aside): the live
/// loops with their last crossings, the next id, and every loop's record.  A restart
/// checkpoint archives it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoopState {
    /// Live loops: id and the crossing that closes it.
    pub live: Vec<(u32, Crossing)>,
    /// The id the next loop gets.
    pub next_id: u32,
    /// Records of every loop so far, indexed by id.
    pub records: Vec<LoopRecord>,
}

impl LoopState {
    /// Checks the state against itself and a cable of `cells` cells: ids below `next_id`,
    /// one record per id, live loops on ordered cells of the cable, live ids distinct and not
    /// closed.  A tracker built from a state that passes cannot index out of bounds.
    pub fn check(&self, cells: usize) -> Result<(), String> {
        if self.records.len() != self.next_id as usize {
            return Err(format!("{} loop records for next id {}", self.records.len(), self.next_id));
        }
        if let Some(r) = self.records.iter().enumerate().find(|(k, r)| r.id as usize != *k) {
            return Err(format!("loop record {} has id {}", r.0, r.1.id));
        }
        if let Some(r) = self.records.iter().find(|r| r.parent.is_some_and(|p| p >= r.id)) {
            return Err(format!("loop record {} names a later loop {:?} as its parent", r.id, r.parent));
        }
        let mut seen = std::collections::BTreeSet::new();
        for (id, c) in &self.live {
            let ok = (*id as usize) < self.records.len()
                && seen.insert(*id)
                && self.records[*id as usize].closed_step.is_none()
                && c.seg_a + 1 < c.seg_b
                && c.seg_b < cells
                && [c.s_start, c.s_end, c.position[0], c.position[1]].iter().all(|v| v.is_finite());
            if !ok {
                return Err(format!("live loop {id} ({c:?}) is not a loop of this cable's records"));
            }
        }
        Ok(())
    }
}

impl LoopTracker {
    /// Events of the last update.
    pub fn events(&self) -> &[LoopEvent] {
        &self.events
    }

    /// Records of every loop so far, indexed by id.
    pub fn records(&self) -> &[LoopRecord] {
        &self.records
    }

    /// The state to restart from.
    pub fn state(&self) -> LoopState {
        LoopState {
            live: self.live.iter().map(|l| (l.id, l.c)).collect(),
            next_id: self.next_id,
            records: self.records.clone(),
        }
    }

    /// A tracker that continues from `state` (checked with [`LoopState::check`] by the
    /// caller).
    pub fn from_state(state: LoopState) -> Self {
        LoopTracker {
            live: state.live.into_iter().map(|(id, c)| Live { id, c }).collect(),
            next_id: state.next_id,
            records: state.records,
            ..Default::default()
        }
    }

    /// Updates with the accepted state of `step` (`stretch[j]` is cell j's stretch).
    /// Returns the events of this step.
    pub fn update(&mut self, step: u64, time: f64, pts: &[V2], ds: f64, stretch: &[f64]) -> &[LoopEvent] {
        self.events.clear();
        self.finder.find(pts, ds);
        let found = &self.finder.crossings;
        self.taken.clear();
        self.taken.resize(found.len(), false);
        self.next_live.clear();
        // Match each live loop to the nearest unclaimed crossing in (s_start, s_end), within
        // a few cells or the loop's own material length, whichever is larger: crossings
        // slide along the strands, fastest just after a loop is born (its size grows like
        // the square root of time), but never by more than the loop's size in one step.
        for l in &self.live {
            let tol = (8.0 * ds).max(l.c.s_end - l.c.s_start);
            let mut best: Option<(f64, usize)> = None;
            for (k, c) in found.iter().enumerate() {
                if self.taken[k] {
                    continue;
                }
                let d = (c.s_start - l.c.s_start).abs() + (c.s_end - l.c.s_end).abs();
                if d <= tol && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, k));
                }
            }
            match best {
                Some((_, k)) => {
                    self.taken[k] = true;
                    self.next_live.push(Live { id: l.id, c: found[k] });
                }
                None => self.events.push(LoopEvent {
                    kind: LoopEventKind::Closed,
                    id: l.id,
                    step,
                    time,
                    s_start: l.c.s_start,
                    s_end: l.c.s_end,
                    position: l.c.position,
                    loops_now: 0,
                }),
            }
        }
        for (k, c) in found.iter().enumerate() {
            if self.taken[k] {
                continue;
            }
            let id = self.next_id;
            self.next_id += 1;
            // Overlap of material ranges with the crossings present at this step (the live
            // ones just matched, with their current ranges, and those formed before it).
            let parent = self
                .next_live
                .iter()
                .find(|l| l.c.s_start <= c.s_end && c.s_start <= l.c.s_end)
                .map(|l| l.id);
            self.next_live.push(Live { id, c: *c });
            self.events.push(LoopEvent {
                kind: LoopEventKind::Formed,
                id,
                step,
                time,
                s_start: c.s_start,
                s_end: c.s_end,
                position: c.position,
                loops_now: 0,
            });
            self.records.push(LoopRecord {
                id,
                formed_step: step,
                formed_time: time,
                closed_step: None,
                closed_time: None,
                s_start: c.s_start,
                s_end: c.s_end,
                position: c.position,
                max_s_length: 0.0,
                max_area: 0.0,
                min_stretch: f64::INFINITY,
                parent,
            });
        }
        std::mem::swap(&mut self.live, &mut self.next_live);
        let now = self.live.len();
        for e in &mut self.events {
            e.loops_now = now;
            if e.kind == LoopEventKind::Closed {
                let r = &mut self.records[e.id as usize];
                r.closed_step = Some(step);
                r.closed_time = Some(time);
            }
        }
        for l in &self.live {
            let r = &mut self.records[l.id as usize];
            r.max_s_length = r.max_s_length.max(l.c.s_end - l.c.s_start);
            r.max_area = r.max_area.max(loop_area(pts, &l.c));
            let m = stretch[l.c.seg_a..=l.c.seg_b].iter().copied().fold(f64::INFINITY, f64::min);
            r.min_stretch = r.min_stretch.min(m);
        }
        &self.events
    }

    /// Crossings (loops) present now.
    pub fn live(&self) -> impl Iterator<Item = (u32, &Crossing)> {
        self.live.iter().map(|l| (l.id, &l.c))
    }

    /// Number of loops present now.
    pub fn count(&self) -> usize {
        self.live.len()
    }

    /// Exact pair tests made by the last update (cost counter).
    pub fn pairs_tested(&self) -> usize {
        self.finder.pairs_tested
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Prolate cycloid `x = th - a sin th, y = -a cos th`, th in [-pi, pi], scaled to unit
    /// length in x: one loop around the middle when a > 1, none when a < 1.
    fn cycloid(n: usize, a: f64) -> Vec<V2> {
        let pi = std::f64::consts::PI;
        (0..=n)
            .map(|i| {
                let th = pi * (2.0 * i as f64 / n as f64 - 1.0);
                V2::new(0.5 + (th - a * th.sin()) / (2.0 * pi), -a * th.cos() / (2.0 * pi))
            })
            .collect()
    }

    fn brute_force(pts: &[V2]) -> Vec<(usize, usize)> {
        let mut v = Vec::new();
        for a in 0..pts.len() - 1 {
            for b in a + 2..pts.len() - 1 {
                if segment_intersection(pts[a], pts[a + 1], pts[b], pts[b + 1]).is_some() {
                    v.push((a, b));
                }
            }
        }
        v.sort();
        v
    }

    #[test]
    fn grid_search_finds_exactly_the_crossings_of_a_brute_force_search() {
        // Random walks (many crossings) and smooth curlicues, several sizes.
        let mut s = 11u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut finder = CrossingFinder::default();
        for n in [4usize, 10, 60, 300] {
            for _ in 0..5 {
                let mut p = V2::zeros();
                let mut pts = vec![p];
                for _ in 0..n {
                    p += V2::new(rnd(), rnd());
                    pts.push(p);
                }
                let mut got: Vec<_> = finder.find(&pts, 1.0).iter().map(|c| (c.seg_a, c.seg_b)).collect();
                got.sort();
                assert_eq!(got, brute_force(&pts), "n = {n}");
            }
        }
        // A prolate cycloid with one loop at its middle.
        let pts = cycloid(400, 1.5);
        assert_eq!(finder.find(&pts, 1.0 / 400.0).len(), 1);
        assert_eq!(brute_force(&pts).len(), 1);
    }

    /// Random numbers for the tests: a 64-bit linear congruential generator (Knuth's MMIX
    /// constants), reproducible from its seed.
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            self.0
        }

        /// Uniform in [-0.5, 0.5) (the top 53 bits).
        fn centred(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }

        /// Uniform in `0..m` (the top 31 bits; m small).
        fn below(&mut self, m: u64) -> u64 {
            (self.next() >> 33) % m
        }
    }

    /// Pairs of non-adjacent segments whose closed bounding boxes overlap: what both
    /// searches test exactly (for points in general position, where no two segments of one
    /// x-monotone chain overlap in x unless they are neighbours).
    fn overlapping_pairs(pts: &[V2]) -> usize {
        let bx = |k: usize| {
            let (p, q) = (pts[k], pts[k + 1]);
            (p.x.min(q.x), p.x.max(q.x), p.y.min(q.y), p.y.max(q.y))
        };
        let mut n = 0;
        for a in 0..pts.len() - 1 {
            for b in a + 2..pts.len() - 1 {
                let (p, q) = (bx(a), bx(b));
                n += usize::from(p.0 <= q.1 && q.0 <= p.1 && p.2 <= q.3 && q.2 <= p.3);
            }
        }
        n
    }

    #[test]
    fn chains_and_grid_find_the_same_crossings_with_the_same_tests_as_brute_force() {
        // Random walks: up to ~150 chains, so the forced chain search walks many pairs of
        // chains that meet only over part of their x range.  Their crossings (order and
        // values) must agree exactly; the exact tests must be the box-overlapping pairs,
        // none skipped.
        let mut r = Lcg(5);
        let (mut chains, mut grid) = (CrossingFinder::default(), CrossingFinder::default());
        for n in [5usize, 17, 60, 300] {
            for _ in 0..6 {
                let mut p = V2::zeros();
                let mut pts = vec![p];
                for _ in 0..n {
                    // A drift in x makes long chains as well as short ones.
                    p += V2::new(r.centred() + 0.3, r.centred());
                    pts.push(p);
                }
                let c = chains.find_with(&pts, 0.1, Strategy::Chains).to_vec();
                let g = grid.find_with(&pts, 0.1, Strategy::Grid).to_vec();
                assert_eq!(c, g, "n = {n}");
                let mut pairs: Vec<_> = c.iter().map(|c| (c.seg_a, c.seg_b)).collect();
                pairs.sort();
                assert_eq!(pairs, brute_force(&pts), "n = {n}");
                assert_eq!(
                    (chains.pairs_tested, grid.pairs_tested),
                    (overlapping_pairs(&pts), overlapping_pairs(&pts)),
                    "n = {n}"
                );
            }
        }
    }

    #[test]
    fn chain_split_matches_its_definition_on_wrinkled_polylines() {
        // Integer coordinates on a small lattice: many vertical segments (dx == 0), also at
        // the start, repeated points, runs of every length around the split's block and
        // much longer.
        let mut r = Lcg(7);
        let mut f = CrossingFinder::default();
        for case in 0..400 {
            let n = 3 + r.below(if case % 2 == 0 { 40 } else { 400 }) as usize;
            let mut dir = 1.0;
            let mut p = V2::new(0.0, 0.0);
            let mut pts = vec![p];
            // Turns every ~20 segments, or every ~200 (long runs the split skips).
            let turn_every = if case % 3 == 0 { 200 } else { 20 };
            for _ in 0..n {
                match r.below(turn_every) {
                    0 => dir = -dir,
                    1..=3 => {}
                    _ => p.x += dir * r.below(3) as f64,
                }
                p.y = r.below(5) as f64 - 2.0;
                pts.push(p);
            }
            assert!(f.build_chains(&pts));
            // Definition: a chain ends before a segment whose direction (sign of dx) is
            // opposite to the last nonzero direction before it; boxes over its points.
            let sign = |k: usize| (pts[k + 1].x - pts[k].x).partial_cmp(&0.0).unwrap() as i8;
            let mut want = Vec::new();
            let (mut first, mut last_dir) = (0, 0);
            for k in 0..n {
                let d = sign(k);
                if d != 0 && last_dir != 0 && d != last_dir {
                    want.push((first, k - 1));
                    first = k;
                }
                if d != 0 {
                    last_dir = d;
                }
            }
            want.push((first, n - 1));
            f.fill_y_ranges(&pts);
            let got: Vec<_> = f.chains.iter().map(|c| (c.first, c.last)).collect();
            assert_eq!(got, want, "case {case}");
            for c in &f.chains {
                let q = &pts[c.first..=c.last + 1];
                let fold = |g: fn(&V2) -> f64, h: fn(f64, f64) -> f64| q.iter().map(g).reduce(h).unwrap();
                let want_box = (
                    fold(|p| p.x, f64::min),
                    fold(|p| p.x, f64::max),
                    fold(|p| p.y, f64::min),
                    fold(|p| p.y, f64::max),
                );
                assert_eq!((c.xmin, c.xmax, c.ymin, c.ymax), want_box, "case {case}");
                assert_eq!(c.increasing, (c.first..=c.last).all(|k| sign(k) >= 0), "case {case}");
            }
            // One coordinate that is not finite, anywhere (at the ends, inside blocks the
            // split skips and inside those it walks), is found by the split.
            for k in
                [0, n, r.below(n as u64) as usize, r.below(n as u64) as usize, r.below(n as u64) as usize]
            {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    for lane in 0..2 {
                        let mut q = pts.clone();
                        q[k][lane] = bad;
                        assert!(!f.build_chains(&q), "case {case}, point {k}, lane {lane}, {bad}");
                        assert!(f.find(&q, 1.0).is_empty());
                    }
                }
            }
        }
    }

    #[test]
    fn a_straight_cable_costs_no_pair_tests() {
        let pts: Vec<V2> = (0..=1000).map(|i| V2::new(i as f64 * 1e-3, 0.0)).collect();
        let mut f = CrossingFinder::default();
        assert!(f.find(&pts, 1e-3).is_empty());
        // Only neighbours share cells, and neighbours are skipped before the exact test.
        assert_eq!(f.pairs_tested, 0);
    }

    #[test]
    fn tracker_reports_formation_and_closing_once() {
        let n = 200;
        let ds = 1.0 / n as f64;
        let mut t = LoopTracker::default();
        let stretch = vec![1.0; n];
        let mut formed = 0;
        let mut closed = 0;
        // The cycloid parameter ramps 0.95 -> 1.2 -> 0.95 in steps of 0.01: the loop forms
        // when a passes 1 and closes when it falls back below 1.
        let ramp: Vec<f64> = (0..=25).chain((0..25).rev()).map(|k| 0.955 + 0.01 * k as f64).collect();
        for (k, a) in ramp.iter().enumerate() {
            for e in t.update(k as u64, k as f64, &cycloid(n, *a), ds, &stretch) {
                match e.kind {
                    LoopEventKind::Formed => formed += 1,
                    LoopEventKind::Closed => closed += 1,
                }
            }
        }
        assert_eq!((formed, closed), (1, 1));
        let r = &t.records[0];
        // a = 1.005 at step 5 (first a > 1); back to 0.995 at step 46.
        assert_eq!((r.formed_step, r.closed_step), (5, Some(46)));
        assert!(r.max_area > 0.0 && r.min_stretch == 1.0);
    }

    /// A spiral of nearly two turns wound inwards from angle -0.5 (radius 1 to 0.3), then a
    /// straight strand out from the centre along angle 0 to radius `reach`: the strand crosses
    /// the inner turn (radius ~0.65) once `reach` passes it, the outer turn (~1) once it passes
    /// that, and the second crossing's material range contains the first's.
    fn spiral(reach: f64) -> Vec<V2> {
        let (th0, th1) = (-0.5, 4.0 * std::f64::consts::PI);
        let r = |th: f64| 1.0 - 0.7 * (th - th0) / (th1 - th0);
        let mut pts: Vec<V2> = (0..=400)
            .map(|i| th0 + (th1 - th0) * i as f64 / 400.0)
            .map(|th| V2::new(r(th) * th.cos(), r(th) * th.sin()))
            .collect();
        let last = pts[pts.len() - 1];
        pts.extend((1..=100).map(|i| last + (V2::new(reach, 0.0) - last) * (i as f64 / 100.0)));
        pts
    }

    #[test]
    fn a_crossing_inside_a_present_loop_is_its_child_and_disjoint_ones_are_distinct() {
        let mut t = LoopTracker::default();
        let ds = 0.02;
        let stretch = vec![1.0; 500];
        // The strand reaches past the inner turn only: one crossing, distinct.
        t.update(0, 0.0, &spiral(0.8), ds, &stretch);
        assert_eq!(t.count(), 1);
        assert!(t.records[0].distinct());
        // Then past the outer turn: a second crossing whose range holds the first's, a child.
        t.update(1, 1.0, &spiral(1.5), ds, &stretch);
        assert_eq!((t.count(), t.records.len()), (2, 2));
        assert_eq!(t.records[1].parent, Some(0));
        assert!(t.state().check(500).is_ok());
        // Both at once on a fresh tracker: the first found is distinct, the other its child.
        let mut fresh = LoopTracker::default();
        fresh.update(0, 0.0, &spiral(1.5), ds, &stretch);
        let parents: Vec<_> = fresh.records.iter().map(|r| r.parent).collect();
        assert_eq!(parents, [None, Some(0)]);
        // Two loops side by side on disjoint stretches of cable are two distinct loops.
        let n = 400;
        let mut twin = cycloid(n / 2, 1.5);
        let right: Vec<V2> = cycloid(n / 2, 1.5).iter().skip(1).map(|p| p + V2::new(1.0, 0.0)).collect();
        twin.extend(right);
        let mut side = LoopTracker::default();
        side.update(0, 0.0, &twin, 1.0 / n as f64, &vec![1.0; n]);
        assert_eq!(side.records.len(), 2);
        assert!(side.records.iter().all(LoopRecord::distinct));
        // A state whose record names a later loop as its parent is refused.
        let mut bad = t.state();
        bad.records[0].parent = Some(1);
        assert!(bad.check(500).is_err());
    }
}
