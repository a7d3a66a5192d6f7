//! A uniform-grid spatial index, rebuilt by counting sort every step or every few (its
//! cells then larger by the moves made in between), so that finding the neighbours of every
//! robot costs O(N) and allocates nothing once warmed up.
//!
//! Each cell's items are stored contiguously together with their positions, so a query
//! reads a few runs of memory instead of jumping around the arrays of bodies; positions
//! are kept current with [`Grid::set_pos`] when an item moves between rebuilds.

use crate::Vec2;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Item {
    pos: Vec2,
    index: u32,
    /// What orders the items of one cell (the robot's identity where robots are stored in
    /// another order).
    key: u32,
}

/// Items (robots or prey) binned into square cells covering a square around the origin.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    inv_cell: f64,
    /// How far an item may be from where it stood at the last rebuild (see
    /// [`Grid::set_pos`]).
    drift: f64,
    half: f64,
    side: usize,
    starts: Vec<u32>,
    fill: Vec<u32>,
    items: Vec<Item>,
    slot: Vec<u32>,
    /// The cells holding items, in cell order, when the last rebuild was sparse; `None`
    /// when it was dense (every cell's `starts` set, and `fill` unused).
    touched: Option<Vec<u32>>,
    /// The cells whose items the last rebuild met out of key order (kept for its storage).
    unsorted: Vec<u32>,
    /// Whether `set_pos` notes an item leaving its cell (in `moved_out`).
    track: bool,
    /// Whether an item has been moved out of the cell the last rebuild put it in.
    moved_out: bool,
    /// How many items query the grid each step ([`Grid::queried_by`]).
    queriers: usize,
}

/// The runs of items, one per row of the 3×3 cells around a point (`start..end` in the
/// grid's order; empty for a row beyond the grid's edge), that a query of those cells
/// reads in a dense grid: see [`Grid::runs_near`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Runs([[u32; 2]; 3]);

/// A rebuild is sparse, touching only the cells that hold items, when the grid has more
/// than this many cells per item and per querier ([`Grid::queried_by`]).
const SPARSE_CELLS_PER_ITEM: usize = 16;

const NO_SLOT: u32 = u32::MAX;

/// The bit a dense rebuild sets on a cell's cursor until the cell's first item is met (see
/// [`Grid::bound`]); a grid holds fewer than 2^31 items.
const UNMET: u32 = 1 << 31;

impl Grid {
    /// A grid covering [-extent, extent]² whose queries find every item within `reach`
    /// of the queried point (and some farther) while no item has moved more than `drift`
    /// since the last rebuild: its cells' side is at least `reach + drift`.
    pub fn new(extent: f64, reach: f64, drift: f64) -> Grid {
        let side = ((2.0 * extent / (reach + drift)).floor() as usize).clamp(1, 2048);
        let cell = 2.0 * extent / side as f64;
        Grid {
            inv_cell: 1.0 / cell,
            drift,
            half: extent,
            side,
            starts: vec![0; side * side + 1],
            // Made by the first sparse rebuild: a dense grid has none.
            fill: Vec::new(),
            items: Vec::new(),
            slot: Vec::new(),
            // Every cell is empty, as after a dense rebuild of nothing.
            touched: None,
            unsorted: Vec::new(),
            track: false,
            moved_out: false,
            queriers: 0,
        }
    }

    /// The grid, which `n` items query every step: it is rebuilt dense (every cell's bounds
    /// set) unless it has more than 16 cells per querier as well as per item. A sparse
    /// grid's query reads each cell's bounds where a dense one's reads each row's, so a
    /// grid of few items queried by many (the prey's, by a large colony) is cheaper dense,
    /// its rebuild's pass over every cell included. The same items either way.
    pub fn queried_by(mut self, n: usize) -> Grid {
        self.queriers = n;
        self
    }

    /// The grid, noting from now on whether [`Grid::set_pos`] moves an item out of its
    /// cell ([`Grid::moved_out`]): for items that seldom move, whose grid need not be
    /// rebuilt until one does.
    pub fn tracking_moves(mut self) -> Grid {
        self.track = true;
        self
    }

    #[inline]
    fn coord(&self, v: f64) -> usize {
        let c = (v + self.half) * self.inv_cell;
        // Truncation is floor for c > 0.
        if c <= 0.0 { 0 } else { (c as usize).min(self.side - 1) }
    }

    #[inline]
    fn cell_of(&self, p: Vec2) -> usize {
        self.coord(p.y) * self.side + self.coord(p.x)
    }

    /// Re-bins items: `pos(i)` is the position of item i for i in 0..n, and `live(i)` says
    /// whether it is indexed at all. The items of a cell are in index order.
    pub fn rebuild(&mut self, n: usize, pos: impl Fn(usize) -> Vec2, live: impl Fn(usize) -> bool) {
        self.rebuild_keyed(n, pos, live, |i| i as u32);
    }

    /// [`Grid::rebuild`], the items of each cell in the order of `key(i)` instead (which
    /// must differ between items): a query then meets them in that order whatever their
    /// indices.
    pub fn rebuild_keyed(
        &mut self,
        n: usize,
        pos: impl Fn(usize) -> Vec2,
        live: impl Fn(usize) -> bool,
        key: impl Fn(usize) -> u32,
    ) {
        let sparse = n.max(self.queriers).saturating_mul(SPARSE_CELLS_PER_ITEM) < self.side * self.side;
        self.rebuild_as(sparse, n, pos, live, key);
    }

    /// [`Grid::rebuild_keyed`], dense (setting every cell) or sparse (only those holding
    /// items, where most are empty): the same grid either way. A sparse rebuild's cell `c`
    /// holds `starts[c]..fill[c]`; a dense one's `starts[c]..starts[c + 1]` (as
    /// [`Grid::bound`] reads them), with no `fill` at all: one array of bounds to clear,
    /// sum and keep, not two.
    fn rebuild_as(
        &mut self,
        sparse: bool,
        n: usize,
        pos: impl Fn(usize) -> Vec2,
        live: impl Fn(usize) -> bool,
        key: impl Fn(usize) -> u32,
    ) {
        let cells = self.side * self.side;
        self.moved_out = false;
        // Empty the cells the last rebuild filled: those it lists if it was sparse, all if
        // it was dense (`fill` made, all zeros, the first time a rebuild is sparse).
        match self.touched.take() {
            Some(mut t) if sparse => {
                for &c in &t {
                    (self.starts[c as usize], self.fill[c as usize]) = (0, 0);
                }
                t.clear();
                self.touched = Some(t);
            }
            None if sparse => {
                self.starts.fill(0);
                self.fill.clear();
                self.fill.resize(cells, 0);
                self.touched = Some(Vec::new());
            }
            // Dense, after either kind: `fill` is not used.
            _ => self.starts.fill(0),
        }
        assert!(n < UNMET as usize, "a grid holds fewer than 2^31 items");
        self.slot.clear();
        self.slot.resize(n, NO_SLOT);
        // Count each cell's items: a sparse rebuild's in `fill[c]`, a dense one's in
        // `starts[c + 1]`.
        for i in 0..n {
            if live(i) {
                let c = self.cell_of(pos(i));
                self.slot[i] = c as u32;
                match self.touched.as_mut() {
                    Some(t) => {
                        if self.fill[c] == 0 {
                            t.push(c as u32);
                        }
                        self.fill[c] += 1;
                    }
                    None => self.starts[c + 1] += 1,
                }
            }
        }
        // Then where each cell's run starts, in what counts as the cell's cursor while it
        // fills: `fill[c]` sparse, `starts[c + 1]` dense, which the filling then leaves at
        // the start of cell c + 1 (`starts[0]` stays 0).
        let mut total = 0;
        match self.touched.as_mut() {
            Some(t) => {
                t.sort_unstable();
                for &c in t.iter() {
                    let c = c as usize;
                    self.starts[c] = total;
                    total += self.fill[c];
                    self.fill[c] = self.starts[c];
                }
            }
            None => {
                // Each cursor marked [`UNMET`] until its cell's first item is met.
                for bound in &mut self.starts[1..] {
                    let count = *bound;
                    *bound = total | UNMET;
                    total += count;
                }
            }
        }
        self.items.clear();
        self.items.resize(total as usize, Item::default());
        // Each cell's run fills in index order; a cell where a key comes after a larger
        // one is noted, to be put in key order after.
        self.unsorted.clear();
        let dense = self.touched.is_none();
        for i in 0..n {
            let c = self.slot[i];
            if c != NO_SLOT {
                let (s, first) = if dense {
                    let cursor = &mut self.starts[c as usize + 1];
                    let (s, first) = (*cursor & !UNMET, *cursor & UNMET != 0);
                    *cursor = s + 1;
                    (s, first)
                } else {
                    let cursor = &mut self.fill[c as usize];
                    let s = *cursor;
                    *cursor = s + 1;
                    (s, s == self.starts[c as usize])
                };
                let k = key(i);
                if !first && self.items[s as usize - 1].key > k {
                    self.unsorted.push(c);
                }
                self.items[s as usize] = Item { pos: pos(i), index: i as u32, key: k };
                self.slot[i] = s;
            }
        }
        // Put those runs in key order (an insertion sort, as runs are short), and say
        // where their items went.
        self.unsorted.sort_unstable();
        self.unsorted.dedup();
        for &c in &self.unsorted {
            let c = c as usize;
            let (a, b) = if dense {
                (self.bound(c), self.bound(c + 1))
            } else {
                (self.starts[c] as usize, self.fill[c] as usize)
            };
            let run = &mut self.items[a..b];
            for s in 1..run.len() {
                let it = run[s];
                let mut k = s;
                while k > 0 && run[k - 1].key > it.key {
                    run[k] = run[k - 1];
                    k -= 1;
                }
                run[k] = it;
            }
            for (s, it) in run.iter().enumerate() {
                self.slot[it.index as usize] = (a + s) as u32;
            }
        }
    }

    /// Where the run of cell `c` starts, after a dense rebuild: `starts[c]`, less the
    /// [`UNMET`] bit of a cell that no item came to.
    #[inline]
    fn bound(&self, c: usize) -> usize {
        (self.starts[c] & !UNMET) as usize
    }

    /// Where item `i` stands in the grid's order (cell after cell, row by row, each cell's
    /// items in key order), if it is indexed.
    #[inline]
    pub fn place(&self, i: usize) -> Option<usize> {
        self.slot.get(i).filter(|&&s| s != NO_SLOT).map(|&s| s as usize)
    }

    /// How many items the last rebuild indexed.
    #[inline]
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether the last rebuild indexed no item.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The item at place `s` of the grid's order (see [`Grid::place`]) and its position:
    /// going through places 0..[`Grid::len`] meets every item cell after cell, so that the
    /// neighbours each one queries were met just before (a pass over all items that reads
    /// far less memory than one in index order, where items lie scattered over the grid).
    #[inline]
    pub fn at_place(&self, s: usize) -> (usize, Vec2) {
        let it = &self.items[s];
        (it.index as usize, it.pos)
    }

    /// Renumbers every item to its place in the grid's order, calling `swap(a, b)` for
    /// each exchange that puts the caller's storage of the items in that order too: the
    /// item at place k becomes item k. Every item must be indexed (as robots all are).
    pub fn renumber_in_order(&mut self, mut swap: impl FnMut(usize, usize)) {
        assert_eq!(self.items.len(), self.slot.len(), "every item is indexed");
        // Follow each cycle of the permutation: after the exchange, the item at `d`
        // belongs there.
        for start in 0..self.slot.len() {
            loop {
                let d = self.slot[start] as usize;
                if d == start {
                    break;
                }
                swap(start, d);
                self.slot.swap(start, d);
            }
        }
        for (k, it) in self.items.iter_mut().enumerate() {
            it.index = k as u32;
        }
    }

    /// Records that item `i` is now at `p`. It stays in its cell: callers move items by
    /// at most the grid's `drift` between rebuilds.
    #[inline]
    pub fn set_pos(&mut self, i: usize, p: Vec2) {
        if let Some(&s) = self.slot.get(i) {
            self.set_pos_at(s, p);
        }
    }

    /// Where item `i` stands in the grid's order, as [`Grid::set_pos_at`] takes it: the
    /// place, or a value no place has if the item is not indexed. It holds until the next
    /// rebuild.
    #[inline]
    pub fn place_of(&self, i: usize) -> u32 {
        self.slot.get(i).copied().unwrap_or(NO_SLOT)
    }

    /// [`Grid::set_pos`] of the item at `place` ([`Grid::place_of`]), read before: the
    /// same change, without reading where the item stands.
    #[inline]
    pub fn set_pos_at(&mut self, place: u32, p: Vec2) {
        if place != NO_SLOT {
            let s = place as usize;
            if self.track {
                // Until an item leaves its cell, where it was is in the cell it was put in.
                let was = self.items[s].pos;
                self.moved_out |= self.cell_of(was) != self.cell_of(p);
            }
            self.items[s].pos = p;
        }
    }

    /// Whether an item has been moved ([`Grid::set_pos`]) out of the cell the last rebuild
    /// put it in, in a grid [`Grid::tracking_moves`] (in any other, always false). Until
    /// one has, a rebuild of the same items, live and keyed as before, would give the same
    /// grid, and every query the same items in the same order.
    pub fn moved_out(&self) -> bool {
        self.moved_out
    }

    /// Calls `f(index, position)` for every item in the 3×3 cells around `p`: every item
    /// within the grid's reach of `p`, and some farther.
    #[inline]
    pub fn for_each_near(&self, p: Vec2, f: impl FnMut(usize, Vec2)) {
        let (x, y) = self.near_cells(p);
        self.visit(x, y, f);
    }

    /// Calls `f(index, position)` for every item in the cells that can hold one within
    /// `radius` of `p`: with `radius` at most the grid's reach, the items
    /// [`Grid::for_each_near`] meets, in the same order, less some of those farther than
    /// `radius`. A short-range query (a contact, a move) reads a few cells instead of nine.
    #[inline]
    pub fn for_each_within(&self, p: Vec2, radius: f64, f: impl FnMut(usize, Vec2)) {
        let r = Vec2::new(radius, radius);
        self.for_each_in(p - r, p + r, f);
    }

    /// Calls `f(index, position)` for every item in the cells that can hold one inside the
    /// box `lo..=hi` (corner to corner), row after row, each row's cells in order: every
    /// item inside the box, and some outside. Its items come in the order
    /// [`Grid::for_each_near`] gives them.
    #[inline]
    pub fn for_each_in(&self, lo: Vec2, hi: Vec2, f: impl FnMut(usize, Vec2)) {
        // An item inside the box now was within `drift` of it at the rebuild that chose
        // its cell.
        let d = self.drift;
        let (x0, x1) = (self.coord(lo.x - d), self.coord(hi.x + d));
        let (y0, y1) = (self.coord(lo.y - d), self.coord(hi.y + d));
        self.visit([x0, x1], [y0, y1], f);
    }

    /// The runs of items [`Grid::for_each_near`] of `p` reads in a dense grid (`None` if
    /// sparse), looked up now so that [`Grid::visit_runs`] reads them later without the
    /// rows' bounds: the 3×3 cells around `p`'s, which hold every item within
    /// [`Grid::near_reach`] of `p` while no item has moved more than the drift since the
    /// rebuild. They hold until the next rebuild.
    #[inline]
    pub fn runs_near(&self, p: Vec2) -> Option<Runs> {
        self.is_dense().then(|| {
            let mut runs = Runs::default();
            self.dense_runs_near_into(p, &mut runs);
            runs
        })
    }

    /// Whether the last rebuild was dense (every cell's bounds set), so that
    /// [`Grid::runs_near`] finds runs.
    #[inline]
    pub fn is_dense(&self) -> bool {
        self.touched.is_none()
    }

    /// [`Grid::runs_near`] of a dense grid, written into `runs`: a pass over every robot
    /// writes them where they are kept, with no copy of them in between.
    #[inline(always)]
    pub fn dense_runs_near_into(&self, p: Vec2, runs: &mut Runs) {
        debug_assert!(self.is_dense());
        let ([x0, x1], [y0, y1]) = self.near_cells(p);
        // The rows beyond the grid's edge, if any, are empty runs.
        runs.0 = [[0; 2]; 3];
        for (run, y) in runs.0.iter_mut().zip(y0..=y1) {
            let row = y * self.side;
            *run = [self.bound(row + x0) as u32, self.bound(row + x1 + 1) as u32];
        }
    }

    /// The columns and rows of the 3×3 cells around `p`'s (fewer at the grid's edge).
    #[inline]
    fn near_cells(&self, p: Vec2) -> ([usize; 2], [usize; 2]) {
        let (cx, cy) = (self.coord(p.x), self.coord(p.y));
        ([cx.saturating_sub(1), (cx + 1).min(self.side - 1)], [cy.saturating_sub(1), (cy + 1).min(self.side - 1)])
    }

    /// How far from a point every item the 3×3 cells around it hold may be: a cell's side
    /// less the drift (at least the reach the grid was made for).
    pub fn near_reach(&self) -> f64 {
        1.0 / self.inv_cell - self.drift
    }

    /// Asks the processor to fetch where item `i` stands in the grid's order (what
    /// [`Grid::set_pos`] reads) into its cache (a hint only: it changes no value).
    #[inline]
    pub fn prefetch_place(&self, i: usize) {
        if let Some(s) = self.slot.get(i) {
            crate::threads::prefetch(s);
        }
    }

    /// Asks the processor to fetch the first items of each of `runs` into its cache (a
    /// hint only: it changes no value).
    #[inline]
    pub fn prefetch_runs(&self, runs: &Runs) {
        for &[a, b] in &runs.0 {
            if a < b {
                crate::threads::prefetch(&self.items[a as usize]);
            }
        }
    }

    /// Calls `f(index, position)` for every item of `runs` (from [`Grid::runs_near`] since
    /// the last rebuild), row after row: the items the query they were looked up for meets,
    /// in the same order.
    #[inline]
    pub fn visit_runs(&self, runs: &Runs, mut f: impl FnMut(usize, Vec2)) {
        for &[a, b] in &runs.0 {
            for it in &self.items[a as usize..b as usize] {
                f(it.index as usize, it.pos);
            }
        }
    }

    /// Calls `f(index, position)` for every item in the cells of columns `x[0]..=x[1]`
    /// and rows `y[0]..=y[1]`, row after row, each row's cells in order.
    #[inline]
    fn visit(&self, [x0, x1]: [usize; 2], [y0, y1]: [usize; 2], mut f: impl FnMut(usize, Vec2)) {
        for y in y0..=y1 {
            let row = y * self.side;
            if self.is_dense() {
                // Dense: the row's cells' runs are one stretch of items.
                let (a, b) = (self.bound(row + x0), self.bound(row + x1 + 1));
                for it in &self.items[a..b] {
                    f(it.index as usize, it.pos);
                }
            } else {
                for c in row + x0..=row + x1 {
                    for it in &self.items[self.starts[c] as usize..self.fill[c] as usize] {
                        f(it.index as usize, it.pos);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_query_finds_every_item_within_one_cell_at_its_current_position() {
        let mut pts: Vec<Vec2> =
            (0..400).map(|i| Vec2::new((i % 20) as f64 * 0.11 - 1.1, (i / 20) as f64 * 0.11 - 1.1)).collect();
        let mut g = Grid::new(1.2, 0.28, 0.02);
        g.rebuild(pts.len(), |i| pts[i], |i| i % 7 != 0);
        pts[5].x += 0.01;
        g.set_pos(5, pts[5]);
        for q in [Vec2::new(0.0, 0.0), Vec2::new(-1.15, 1.0), Vec2::new(0.33, -0.71), pts[5]] {
            let mut found = vec![];
            g.for_each_near(q, |i, p| found.push((i, p)));
            for (i, p) in pts.iter().enumerate() {
                let close = (*p - q).norm() <= 0.3;
                let hit = found.iter().find(|f| f.0 == i);
                if close && i % 7 != 0 {
                    assert_eq!(hit.map(|h| h.1), Some(*p), "missed {i}");
                }
                if i % 7 == 0 {
                    assert!(hit.is_none());
                }
            }
        }
    }

    /// A reproducible scatter of numbers in [0, 1) from `state` (a linear congruential
    /// sequence).
    fn scatter(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn a_short_query_meets_every_item_in_its_radius_in_the_order_of_the_full_query() {
        let mut unit = scatter(0x2545_f491_4f6c_dd1d);
        let (reach, drift) = (0.3, 0.05);
        let (mut total_near, mut total_within) = (0, 0);
        for (sparse, n) in [(true, 300), (false, 900)] {
            let mut pts: Vec<Vec2> = (0..n).map(|_| Vec2::new(2.4 * unit() - 1.2, 2.4 * unit() - 1.2)).collect();
            let mut g = Grid::new(1.25, reach, drift);
            g.rebuild_as(sparse, n, |i| pts[i], |i| i % 9 != 4, |i| i as u32);
            // Every item moves by up to the drift after the rebuild.
            for (i, p) in pts.iter_mut().enumerate() {
                let (d, a) = (drift * unit(), std::f64::consts::TAU * unit());
                *p = *p + Vec2::from_angle(a) * d;
                g.set_pos(i, *p);
            }
            for _ in 0..400 {
                let q = Vec2::new(2.5 * unit() - 1.25, 2.5 * unit() - 1.25);
                let radius = reach * unit();
                let (mut near, mut within) = (vec![], vec![]);
                g.for_each_near(q, |i, p| near.push((i, p)));
                g.for_each_within(q, radius, |i, p| within.push((i, p)));
                // What the short query meets, it meets in the full query's order.
                let mut rest = near.iter();
                assert!(within.iter().all(|w| rest.any(|x| x == w)), "{q:?} {radius}: {within:?} not in {near:?}");
                for (i, p) in pts.iter().enumerate() {
                    if i % 9 != 4 && (*p - q).norm() <= radius {
                        assert!(within.contains(&(i, *p)), "{q:?} {radius}: item {i} at {p:?} missed");
                    }
                }
                if radius <= reach / 3.0 {
                    total_near += near.len();
                    total_within += within.len();
                }
            }
        }
        // It reads fewer cells: queries up to a third of the reach long meet fewer than
        // half the items.
        assert!(2 * total_within < total_near, "{total_within} of {total_near}");
    }

    #[test]
    fn runs_looked_up_before_the_items_move_meet_what_the_query_meets_after() {
        let mut unit = scatter(0x9e37_79b9_7f4a_7c15);
        let (reach, drift, n) = (0.3, 0.05, 900);
        let mut pts: Vec<Vec2> = (0..n).map(|_| Vec2::new(2.4 * unit() - 1.2, 2.4 * unit() - 1.2)).collect();
        let mut g = Grid::new(1.25, reach, drift);
        g.rebuild_as(false, n, |i| pts[i], |i| i % 9 != 4, |i| i as u32);
        let queries: Vec<Vec2> = (0..400).map(|_| Vec2::new(2.5 * unit() - 1.25, 2.5 * unit() - 1.25)).collect();
        // Each looked up into what held the last point's runs, as a step's pass does, and the
        // same as looked up alone.
        let mut held = Runs([[7, 900]; 3]);
        let runs: Vec<Runs> = queries
            .iter()
            .map(|&q| {
                g.dense_runs_near_into(q, &mut held);
                assert_eq!(g.runs_near(q), Some(held));
                held
            })
            .collect();
        // Then the items move by up to the drift, as they do in a step.
        for (i, p) in pts.iter_mut().enumerate() {
            *p = *p + Vec2::from_angle(std::f64::consts::TAU * unit()) * (drift * unit());
            g.set_pos(i, *p);
        }
        assert!(g.near_reach() >= reach, "{} against the reach {reach}", g.near_reach());
        let (mut met, mut within) = (0, 0);
        for (k, &q) in queries.iter().enumerate() {
            // The runs meet what the 3×3 query meets now, in its order, every item within
            // the near reach among them.
            let (mut around, mut from_runs) = (vec![], vec![]);
            g.for_each_near(q, |i, p| around.push((i, p)));
            g.visit_runs(&runs[k], |i, p| from_runs.push((i, p)));
            assert_eq!(from_runs, around, "query {k}");
            for (i, p) in pts.iter().enumerate() {
                if i % 9 != 4 && (*p - q).norm() <= g.near_reach() {
                    assert!(from_runs.contains(&(i, *p)), "query {k}: item {i} within the near reach missed");
                    within += 1;
                }
            }
            met += from_runs.len();
        }
        assert!(within > 4000 && met > within, "{met} items met, {within} of them within the near reach");
        // A sparse grid has no runs.
        g.rebuild_as(true, n, |i| pts[i], |_| true, |i| i as u32);
        assert_eq!(g.runs_near(Vec2::new(0.0, 0.0)), None);
    }

    #[test]
    fn sparse_and_dense_rebuilds_make_the_same_grid_whatever_came_before() {
        // Points over a grid of 40×40 cells, a few to a cell where they crowd, some not
        // indexed, keyed against their index so that runs are sorted.
        let points = |n: usize, shift: usize| -> Vec<Vec2> {
            (0..n)
                .map(|i| {
                    let k = i * 7 + shift;
                    Vec2::new(((k * 37) % 101) as f64 * 0.019 - 0.95, ((k * 53) % 89) as f64 * 0.021 - 0.93)
                })
                .collect()
        };
        let key = |i: usize| (5000 - 3 * i) as u32;
        let live = |i: usize| i % 5 != 3;
        // Queries around every point, and at the corners and centre.
        let seen = |g: &Grid, pts: &[Vec2]| {
            let places: Vec<Option<usize>> = (0..pts.len()).map(|i| g.place(i)).collect();
            let mut met = vec![];
            let corners = [Vec2::new(-1.0, -1.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 0.0)];
            for &q in pts.iter().chain(&corners) {
                g.for_each_near(q, |i, p| met.push((i, p.x, p.y)));
            }
            (places, met)
        };
        // One grid goes through every kind of change; each state is compared with a new
        // grid rebuilt once in the other way.
        let mut g = Grid::new(1.0, 0.04, 0.01);
        for (round, (sparse, n)) in
            [(true, 30), (true, 12), (false, 300), (true, 25), (false, 40), (false, 500), (true, 0), (true, 9)]
                .into_iter()
                .enumerate()
        {
            let pts = points(n, round);
            g.rebuild_as(sparse, n, |i| pts[i], live, key);
            let mut fresh = Grid::new(1.0, 0.04, 0.01);
            fresh.rebuild_as(!sparse, n, |i| pts[i], live, key);
            let (places, met) = seen(&g, &pts);
            let (their_places, their_met) = seen(&fresh, &pts);
            assert_eq!((&places, &met), (&their_places, &their_met), "round {round}");
            let indexed = (0..n).filter(|&i| live(i)).count();
            assert_eq!(places.iter().filter(|p| p.is_some()).count(), indexed);
            // Each indexed item is met at least by the query at its own position.
            assert!(met.len() >= indexed, "round {round}: {} met", met.len());
        }
        // Few items in many cells take the sparse way, many the dense one.
        g.rebuild(10, |i| Vec2::new(i as f64 * 0.1 - 0.5, 0.0), |_| true);
        assert!(g.touched.is_some());
        g.rebuild(1000, |i| Vec2::new((i % 40) as f64 * 0.05 - 0.99, (i / 40) as f64 * 0.05 - 0.99), |_| true);
        assert!(g.touched.is_none());
        // Queried by many, a grid of few items takes the dense way, and meets them alike.
        let few: Vec<Vec2> = (0..10).map(|i| Vec2::new(i as f64 * 0.1 - 0.5, 0.02 * i as f64)).collect();
        let mut queried = Grid::new(1.0, 0.04, 0.01).queried_by(1000);
        queried.rebuild(10, |i| few[i], |_| true);
        assert!(queried.touched.is_none());
        g.rebuild(10, |i| few[i], |_| true);
        assert!(g.touched.is_some());
        assert_eq!(seen(&queried, &few), seen(&g, &few));
        // Queried by few, it stays sparse.
        let mut little = Grid::new(1.0, 0.04, 0.01).queried_by(20);
        little.rebuild(10, |i| few[i], |_| true);
        assert!(little.touched.is_some());
    }

    #[test]
    fn going_through_the_places_meets_every_indexed_item_once_cell_after_cell() {
        // Items of which every third is not indexed, several to a cell, in a grid rebuilt
        // dense and then sparse.
        let pts: Vec<Vec2> = (0..400)
            .map(|i| Vec2::new(((i * 29) % 89) as f64 * 0.022 - 1.0, ((i * 61) % 83) as f64 * 0.024 - 1.0))
            .collect();
        let live = |i: usize| i % 3 != 1;
        for sparse in [false, true] {
            let mut g = Grid::new(1.1, 0.2, 0.0);
            g.rebuild_as(sparse, pts.len(), |i| pts[i], live, |i| i as u32);
            assert_eq!(g.touched.is_some(), sparse);
            let indexed = (0..pts.len()).filter(|&i| live(i)).count();
            assert_eq!(g.len(), indexed);
            assert!(!g.is_empty());
            let mut met = vec![false; pts.len()];
            let mut last_cell = 0;
            for s in 0..g.len() {
                let (i, p) = g.at_place(s);
                assert!(live(i) && !met[i], "item {i} at place {s}");
                met[i] = true;
                assert_eq!(p, pts[i]);
                assert_eq!(g.place(i), Some(s));
                let cell = g.cell_of(p);
                assert!(cell >= last_cell, "place {s}: cell {cell} after {last_cell}");
                last_cell = cell;
            }
        }
        let mut none = Grid::new(1.1, 0.2, 0.0);
        none.rebuild(3, |i| pts[i], |_| false);
        assert!(none.is_empty());
    }

    #[test]
    fn keyed_items_are_met_in_key_order_and_renumbering_stores_them_in_grid_order() {
        // 300 points, several to a cell, keyed against their index.
        let pts: Vec<Vec2> = (0..300)
            .map(|i| Vec2::new(((i * 37) % 101) as f64 * 0.02 - 1.0, ((i * 53) % 97) as f64 * 0.02 - 1.0))
            .collect();
        let key = |i: usize| (1000 - i) as u32;
        let mut g = Grid::new(1.1, 0.25, 0.0);
        g.rebuild_keyed(pts.len(), |i| pts[i], |_| true, key);
        let mut crowded = 0;
        for q in [Vec2::new(0.0, 0.0), Vec2::new(-0.7, 0.4), Vec2::new(0.5, -0.9)] {
            let mut met = vec![];
            g.for_each_near(q, |i, p| {
                assert_eq!(p, pts[i]);
                met.push(i);
            });
            // The items of each cell come together, in key order.
            for w in met.windows(2) {
                if g.cell_of(pts[w[0]]) == g.cell_of(pts[w[1]]) {
                    assert!(key(w[0]) < key(w[1]), "{w:?}");
                    crowded += 1;
                }
            }
        }
        assert!(crowded > 10, "cells hold several items: {crowded}");
        // Each item's place in the grid's order, then the caller's storage put in it.
        let order: Vec<usize> = (0..pts.len()).map(|i| g.place(i).unwrap()).collect();
        let mut stored: Vec<usize> = (0..pts.len()).collect();
        g.renumber_in_order(|a, b| stored.swap(a, b));
        for (i, &place) in order.iter().enumerate() {
            assert_eq!(stored[place], i, "item {i} is stored at its place");
            assert_eq!(g.place(place), Some(place), "and renumbered to it");
        }
        let mut seen = vec![];
        g.for_each_near(Vec2::new(0.0, 0.0), |i, p| seen.push((i, p)));
        assert!(seen.iter().all(|&(i, p)| pts[stored[i]] == p));
    }
}
