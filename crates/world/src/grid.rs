//! A uniform-grid spatial index, rebuilt every step by counting sort, so that finding the
//! neighbours of every robot costs O(N) and allocates nothing once warmed up.
//!
//! Each cell's items are stored contiguously together with their positions, so a query
//! reads a few runs of memory instead of jumping around the arrays of bodies; positions
//! are kept current with [`Grid::set_pos`] when an item moves between rebuilds.

use crate::Vec2;

#[derive(Clone, Copy, Debug, Default)]
struct Item {
    pos: Vec2,
    index: u32,
    /// What orders the items of one cell (the robot's identity where robots are stored in
    /// another order).
    key: u32,
}

/// Items (robots or prey) binned into square cells covering a square around the origin.
#[derive(Clone, Debug)]
pub struct Grid {
    inv_cell: f64,
    half: f64,
    side: usize,
    starts: Vec<u32>,
    fill: Vec<u32>,
    items: Vec<Item>,
    slot: Vec<u32>,
}

const NO_SLOT: u32 = u32::MAX;

impl Grid {
    /// A grid covering [-extent, extent]² with cells of side at least `cell` metres. A
    /// query returns every item within `cell` of the queried point (and some farther).
    pub fn new(extent: f64, cell: f64) -> Grid {
        let side = ((2.0 * extent / cell).floor() as usize).clamp(1, 2048);
        let cell = 2.0 * extent / side as f64;
        Grid {
            inv_cell: 1.0 / cell,
            half: extent,
            side,
            starts: vec![0; side * side + 1],
            fill: vec![0; side * side],
            items: Vec::new(),
            slot: Vec::new(),
        }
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
        self.starts.fill(0);
        self.slot.clear();
        self.slot.resize(n, NO_SLOT);
        // Keys rising with the index leave every cell's run in key order as it is filled.
        let mut keys_rise = true;
        for i in 1..n {
            keys_rise &= key(i) > key(i - 1);
        }
        for i in 0..n {
            if live(i) {
                let c = self.cell_of(pos(i));
                self.slot[i] = c as u32;
                self.starts[c + 1] += 1;
            }
        }
        for c in 0..self.side * self.side {
            self.starts[c + 1] += self.starts[c];
        }
        let total = self.starts[self.side * self.side] as usize;
        self.items.clear();
        self.items.resize(total, Item::default());
        self.fill.copy_from_slice(&self.starts[..self.side * self.side]);
        for i in 0..n {
            let c = self.slot[i];
            if c != NO_SLOT {
                let s = self.fill[c as usize];
                self.items[s as usize] = Item { pos: pos(i), index: i as u32, key: key(i) };
                self.fill[c as usize] = s + 1;
                self.slot[i] = s;
            }
        }
        if keys_rise {
            return;
        }
        // Each cell's run is in index order: put it in key order (an insertion sort, as
        // runs are short), and say where its items went.
        for c in 0..self.side * self.side {
            let (a, b) = (self.starts[c] as usize, self.starts[c + 1] as usize);
            if b - a < 2 {
                continue;
            }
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

    /// Where item `i` stands in the grid's order (cell after cell, row by row, each cell's
    /// items in key order), if it is indexed.
    #[inline]
    pub fn place(&self, i: usize) -> Option<usize> {
        self.slot.get(i).filter(|&&s| s != NO_SLOT).map(|&s| s as usize)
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
    /// less than the margin the cell size allows between rebuilds.
    #[inline]
    pub fn set_pos(&mut self, i: usize, p: Vec2) {
        if let Some(&s) = self.slot.get(i)
            && s != NO_SLOT
        {
            self.items[s as usize].pos = p;
        }
    }

    /// Calls `f(index, position)` for every item in the 3×3 cells around `p`.
    #[inline]
    pub fn for_each_near(&self, p: Vec2, mut f: impl FnMut(usize, Vec2)) {
        let cx = self.coord(p.x);
        let cy = self.coord(p.y);
        let x0 = cx.saturating_sub(1);
        let x1 = (cx + 1).min(self.side - 1);
        for y in cy.saturating_sub(1)..=(cy + 1).min(self.side - 1) {
            let row = y * self.side;
            let a = self.starts[row + x0] as usize;
            let b = self.starts[row + x1 + 1] as usize;
            for it in &self.items[a..b] {
                f(it.index as usize, it.pos);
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
        let mut g = Grid::new(1.2, 0.3);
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

    #[test]
    fn keyed_items_are_met_in_key_order_and_renumbering_stores_them_in_grid_order() {
        // 300 points, several to a cell, keyed against their index.
        let pts: Vec<Vec2> = (0..300)
            .map(|i| Vec2::new(((i * 37) % 101) as f64 * 0.02 - 1.0, ((i * 53) % 97) as f64 * 0.02 - 1.0))
            .collect();
        let key = |i: usize| (1000 - i) as u32;
        let mut g = Grid::new(1.1, 0.25);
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
