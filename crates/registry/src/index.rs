//! Finding the registered images near a pose: a uniform grid of square cells over the
//! path's positions, each cell listing its images. A query visits only the cells its disc
//! touches, so it costs the same on a path of 200 images as on one of 200 000 (O(1) for a
//! fixed radius, however long or tangled the path).

use std::collections::HashMap;

/// A point in a cell: its id and position.
type Entry = (u32, f64, f64);

/// A grid over 2-D points.
#[derive(Clone, Debug, Default)]
pub struct SpatialIndex {
    cell: f64,
    /// Each cell's points, with their positions (so a query reads nothing else).
    cells: HashMap<(i64, i64), Vec<Entry>>,
}

impl SpatialIndex {
    /// An empty index with cells `cell` units a side (about the usual query radius).
    pub fn new(cell: f64) -> SpatialIndex {
        SpatialIndex {
            cell: cell.max(1e-9),
            cells: HashMap::new(),
        }
    }

    fn key(&self, x: f64, y: f64) -> (i64, i64) {
        (
            (x / self.cell).floor() as i64,
            (y / self.cell).floor() as i64,
        )
    }

    /// Adds point number `id` at `(x, y)`.
    pub fn insert(&mut self, id: u32, x: f64, y: f64) {
        let key = self.key(x, y);
        self.cells.entry(key).or_default().push((id, x, y));
    }

    /// The points within `radius` of `(x, y)`: their ids and distances, in no order.
    /// A disc wider than the cells there are (a radius far above the cell's size, or a
    /// position far off) reads every cell instead, so no query costs more than a scan.
    pub fn within(&self, x: f64, y: f64, radius: f64) -> impl Iterator<Item = (u32, f64)> + '_ {
        let (x0, y0) = self.key(x - radius, y - radius);
        let (x1, y1) = self.key(x + radius, y + radius);
        let span = |a: i64, b: i64| b.saturating_sub(a).saturating_add(1).max(0) as u64;
        let visited = span(x0, x1).saturating_mul(span(y0, y1));
        let by_cell = (visited <= self.cells.len() as u64).then(|| {
            (y0..=y1)
                .flat_map(move |cy| (x0..=x1).map(move |cx| (cx, cy)))
                .filter_map(|key| self.cells.get(&key))
        });
        let every = by_cell.is_none().then(|| self.cells.values());
        by_cell
            .into_iter()
            .flatten()
            .chain(every.into_iter().flatten())
            .flatten()
            .map(move |&(id, px, py)| (id, (px - x).hypot(py - y)))
            .filter(move |&(_, d)| d <= radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_what_a_scan_finds() {
        let points: Vec<(f64, f64)> = (0..2000)
            .map(|i| {
                let t = f64::from(i) * 0.37;
                (t.cos() * 300.0 + t * 5.0, t.sin() * 200.0)
            })
            .collect();
        let mut index = SpatialIndex::new(64.0);
        for (i, &(x, y)) in points.iter().enumerate() {
            index.insert(i as u32, x, y);
        }
        for &(qx, qy, r) in &[(0.0, 0.0, 64.0), (1000.0, -50.0, 100.0), (-9e3, 0.0, 30.0)] {
            let within = |&(x, y): &(f64, f64)| (x - qx).hypot(y - qy) <= r;
            let mut found: Vec<u32> = index.within(qx, qy, r).map(|(i, _)| i).collect();
            found.sort_unstable();
            let scan: Vec<u32> = (0..points.len() as u32)
                .filter(|&i| within(&points[i as usize]))
                .collect();
            assert_eq!(found, scan);
        }
    }

    #[test]
    fn a_query_wider_than_the_grid_reads_no_more_than_every_cell() {
        let mut index = SpatialIndex::new(1e-9);
        index.insert(0, 0.0, 0.0);
        index.insert(1, 5.0, 0.0);
        // 1e19 cells a side: visited one by one this would never end.
        let mut found: Vec<u32> = index.within(0.0, 0.0, 1e10).map(|(i, _)| i).collect();
        found.sort_unstable();
        assert_eq!(found, [0, 1]);
        assert_eq!(index.within(f64::NAN, 0.0, 1.0).count(), 0);
        assert_eq!(index.within(0.0, 0.0, f64::INFINITY).count(), 2);
    }
}
