//! Iso-lines and filled bands of a scalar field sampled on a grid, some samples missing.
//!
//! Marching squares with the centre-value rule for saddles: each grid cell whose four corners
//! all have values is split into four triangles about its centre, whose value is the mean of
//! the corners, and the field is taken as linear on each triangle. An iso-line is then exact
//! on every triangle, and the bands between two levels are the same triangles clipped to
//! `lo ≤ v < hi`, so lines and bands meet without gaps. Cells with a missing corner are left
//! out of both.
//!
//! Coordinates are grid coordinates: `(i, j)` with `i` along the horizontal axis, fractional
//! between samples.

use std::collections::HashMap;

/// A scalar field on an `columns × rows` grid, row by row (`values[j * columns + i]`).
#[derive(Debug, Clone, Copy)]
pub struct Field<'a> {
    /// Number of samples along the horizontal axis, at least 2.
    pub columns: usize,
    /// Number of samples along the vertical axis, at least 2.
    pub rows: usize,
    /// The samples; `None` where the field is undefined.
    pub values: &'a [Option<f64>],
}

/// A point in grid coordinates.
pub type GridPoint = [f64; 2];

/// One connected piece of an iso-line.
#[derive(Debug, Clone, PartialEq)]
pub struct IsoLine {
    /// The vertices in order.
    pub points: Vec<GridPoint>,
    /// Whether the last vertex joins the first.
    pub closed: bool,
}

/// A vertex of a triangle: position and value.
type Vertex = (GridPoint, f64);

/// Identifies a triangle edge independently of the triangle: its two end vertices, each a grid
/// sample (`0..columns*rows`) or a cell centre (after the samples).
type EdgeKey = (usize, usize);

impl Field<'_> {
    fn value(&self, i: usize, j: usize) -> Option<f64> {
        self.values[j * self.columns + i]
    }

    /// The four corner values of cell `(i, j)` (lower-left corner `(i, j)`), counter-clockwise
    /// from it, when all are present.
    fn corners(&self, i: usize, j: usize) -> Option<[f64; 4]> {
        Some([self.value(i, j)?, self.value(i + 1, j)?, self.value(i + 1, j + 1)?, self.value(i, j + 1)?])
    }

    /// Whether cell `(i, j)` has all four corners.
    pub fn cell_is_complete(&self, i: usize, j: usize) -> bool {
        self.corners(i, j).is_some()
    }

    /// The four triangles of cell `(i, j)`, each `[corner, next corner, centre]` with the vertex
    /// ids used for edge keys.
    fn triangles(&self, i: usize, j: usize, corners: [f64; 4]) -> [[(usize, Vertex); 3]; 4] {
        let positions = [[i, j], [i + 1, j], [i + 1, j + 1], [i, j + 1]];
        let id = |[x, y]: [usize; 2]| y * self.columns + x;
        let centre_id = self.columns * self.rows + j * (self.columns - 1) + i;
        let centre = ([i as f64 + 0.5, j as f64 + 0.5], corners.iter().sum::<f64>() / 4.0);
        let vertex = |k: usize| {
            let [x, y] = positions[k];
            (id(positions[k]), ([x as f64, y as f64], corners[k]))
        };
        std::array::from_fn(|k| [vertex(k), vertex((k + 1) % 4), (centre_id, centre)])
    }

    /// The iso-lines `v = level`, each a chain of segments joined where they share an edge
    /// crossing. A sample exactly at the level counts as above it.
    pub fn iso_lines(&self, level: f64) -> Vec<IsoLine> {
        let mut nodes: Vec<GridPoint> = Vec::new();
        let mut node_of: HashMap<EdgeKey, usize> = HashMap::new();
        let mut links: Vec<[Option<usize>; 2]> = Vec::new();
        let mut node = |key: EdgeKey, a: &Vertex, b: &Vertex, nodes: &mut Vec<GridPoint>, links: &mut Vec<[Option<usize>; 2]>| {
            *node_of.entry(key).or_insert_with(|| {
                let t = (level - a.1) / (b.1 - a.1);
                nodes.push([a.0[0] + t * (b.0[0] - a.0[0]), a.0[1] + t * (b.0[1] - a.0[1])]);
                links.push([None, None]);
                nodes.len() - 1
            })
        };
        for j in 0..self.rows - 1 {
            for i in 0..self.columns - 1 {
                let Some(corners) = self.corners(i, j) else { continue };
                if corners.iter().all(|&v| v >= level) || corners.iter().all(|&v| v < level) {
                    continue;
                }
                for triangle in self.triangles(i, j, corners) {
                    let mut ends = [0usize; 2];
                    let mut found = 0;
                    for k in 0..3 {
                        let (id_a, a) = &triangle[k];
                        let (id_b, b) = &triangle[(k + 1) % 3];
                        if (a.1 >= level) != (b.1 >= level) && found < 2 {
                            ends[found] = node((*id_a.min(id_b), *id_a.max(id_b)), a, b, &mut nodes, &mut links);
                            found += 1;
                        }
                    }
                    if found == 2 && ends[0] != ends[1] {
                        link(&mut links, ends[0], ends[1]);
                        link(&mut links, ends[1], ends[0]);
                    }
                }
            }
        }
        trace(&nodes, &links)
    }

    /// The region `lo ≤ v < hi` as polygons in grid coordinates: whole cells inside the band,
    /// merged into horizontal runs, and clipped triangles of the cells a level crosses.
    pub fn band(&self, lo: f64, hi: f64) -> Vec<Vec<GridPoint>> {
        let inside = |v: f64| v >= lo && v < hi;
        let mut polygons = Vec::new();
        for j in 0..self.rows - 1 {
            let whole = |i: usize| self.corners(i, j).is_some_and(|c| c.iter().all(|&v| inside(v)));
            row_runs(self.columns - 1, j, whole, &mut polygons);
            for i in 0..self.columns - 1 {
                let Some(corners) = self.corners(i, j) else { continue };
                if whole(i) || corners.iter().all(|&v| v < lo) || corners.iter().all(|&v| v >= hi) {
                    continue;
                }
                for triangle in self.triangles(i, j, corners) {
                    let clipped = clip(&clip(&triangle.map(|(_, v)| v), |v| v - lo), |v| hi - v);
                    if clipped.len() >= 3 {
                        polygons.push(clipped.into_iter().map(|(p, _)| p).collect());
                    }
                }
            }
        }
        polygons
    }

    /// The cells with a missing corner, merged into horizontal runs of rectangles.
    pub fn incomplete_cells(&self) -> Vec<Vec<GridPoint>> {
        let mut polygons = Vec::new();
        for j in 0..self.rows - 1 {
            row_runs(self.columns - 1, j, |i| !self.cell_is_complete(i, j), &mut polygons);
        }
        polygons
    }
}

/// Adds the runs of consecutive marked cells of row `j` (cells `0..cells`), each as one
/// rectangle.
fn row_runs(cells: usize, j: usize, marked: impl Fn(usize) -> bool, out: &mut Vec<Vec<GridPoint>>) {
    let mut start = None;
    for i in 0..=cells {
        match (i < cells && marked(i), start) {
            (true, None) => start = Some(i),
            (false, Some(first)) => {
                out.push(rectangle(first, i, j));
                start = None;
            }
            _ => {}
        }
    }
}

/// The cells `start..end` of row `j` as one rectangle.
fn rectangle(start: usize, end: usize, j: usize) -> Vec<GridPoint> {
    let (x0, x1, y0, y1) = (start as f64, end as f64, j as f64, j as f64 + 1.0);
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

fn link(links: &mut [[Option<usize>; 2]], from: usize, to: usize) {
    let slots = &mut links[from];
    if slots.contains(&Some(to)) {
        return;
    }
    if slots[0].is_none() {
        slots[0] = Some(to);
    } else if slots[1].is_none() {
        slots[1] = Some(to);
    }
}

/// Chains linked nodes into lines: open lines from their free ends first, then closed loops.
fn trace(nodes: &[GridPoint], links: &[[Option<usize>; 2]]) -> Vec<IsoLine> {
    let mut used = vec![false; nodes.len()];
    let mut lines = Vec::new();
    let degree = |n: usize| links[n].iter().flatten().count();
    let starts = (0..nodes.len()).filter(|&n| degree(n) == 1).chain((0..nodes.len()).filter(|&n| degree(n) == 2));
    for start in starts.collect::<Vec<_>>() {
        if used[start] {
            continue;
        }
        let mut points = vec![nodes[start]];
        used[start] = true;
        let (mut previous, mut current) = (start, start);
        let closed = loop {
            let next = links[current].iter().flatten().copied().find(|&n| n != previous && !used[n]);
            match next {
                Some(n) => {
                    used[n] = true;
                    points.push(nodes[n]);
                    (previous, current) = (current, n);
                }
                None => break degree(start) == 2 && links[current].contains(&Some(start)) && points.len() > 2,
            }
        };
        if points.len() >= 2 {
            lines.push(IsoLine { points, closed });
        }
    }
    lines
}

/// Sutherland–Hodgman clipping of a convex polygon with linearly varying values to the side
/// where `signed(value) ≥ 0`.
fn clip(polygon: &[Vertex], signed: impl Fn(f64) -> f64) -> Vec<Vertex> {
    let mut out = Vec::with_capacity(polygon.len() + 2);
    for k in 0..polygon.len() {
        let a = polygon[k];
        let b = polygon[(k + 1) % polygon.len()];
        let (sa, sb) = (signed(a.1), signed(b.1));
        if sa >= 0.0 {
            out.push(a);
        }
        if (sa >= 0.0) != (sb >= 0.0) {
            let t = sa / (sa - sb);
            let lerp = |x: f64, y: f64| x + t * (y - x);
            out.push(([lerp(a.0[0], b.0[0]), lerp(a.0[1], b.0[1])], lerp(a.1, b.1)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `v = x + 2y` sampled on a 4×3 grid: linear, so every iso-line is a straight segment.
    fn plane() -> Vec<Option<f64>> {
        (0..3).flat_map(|j| (0..4).map(move |i| Some(i as f64 + 2.0 * j as f64))).collect()
    }

    #[test]
    fn an_iso_line_of_a_linear_field_is_one_straight_segment_chain_on_the_level() {
        let values = plane();
        let field = Field { columns: 4, rows: 3, values: &values };
        let lines = field.iso_lines(2.5);
        assert_eq!(lines.len(), 1);
        let line = &lines[0];
        assert!(!line.closed);
        for [x, y] in &line.points {
            assert!((x + 2.0 * y - 2.5).abs() < 1e-12, "({x}, {y}) is off the level");
        }
        // It runs from the bottom edge (y = 0, x = 2.5) to the left edge (x = 0, y = 1.25).
        let ends = [line.points[0], line.points[line.points.len() - 1]];
        assert!(ends.iter().any(|p| (p[0] - 2.5).abs() < 1e-12 && p[1].abs() < 1e-12));
        assert!(ends.iter().any(|p| p[0].abs() < 1e-12 && (p[1] - 1.25).abs() < 1e-12));
    }

    #[test]
    fn a_peak_gives_a_closed_loop_around_it() {
        let mut values = vec![Some(0.0); 9];
        values[4] = Some(1.0);
        let field = Field { columns: 3, rows: 3, values: &values };
        let lines = field.iso_lines(0.5);
        assert_eq!(lines.len(), 1);
        assert!(lines[0].closed);
    }

    #[test]
    fn bands_tile_the_complete_cells_exactly() {
        let values = plane();
        let field = Field { columns: 4, rows: 3, values: &values };
        let levels = [-1.0, 1.3, 2.0, 4.7, 100.0];
        let area: f64 = levels.windows(2).flat_map(|w| field.band(w[0], w[1])).map(|p| polygon_area(&p)).sum();
        assert!((area - 6.0).abs() < 1e-12, "bands cover {area} of 6 cells");
        // The band below x + 2y = 2 is the triangle with corners (0,0), (2,0), (0,1).
        let low: f64 = field.band(-1.0, 2.0).iter().map(|p| polygon_area(p)).sum();
        assert!((low - 1.0).abs() < 1e-12, "{low}");
    }

    #[test]
    fn cells_with_a_missing_corner_have_no_lines_or_bands_and_are_listed() {
        let mut values = plane();
        values[5] = None; // (1, 1): touches cells (0,0), (1,0), (0,1), (1,1)
        let field = Field { columns: 4, rows: 3, values: &values };
        let complete: f64 = field.band(-1.0, 100.0).iter().map(|p| polygon_area(p)).sum();
        let missing: f64 = field.incomplete_cells().iter().map(|p| polygon_area(p)).sum();
        assert_eq!((complete, missing), (2.0, 4.0));
        for line in field.iso_lines(3.5) {
            assert!(line.points.iter().all(|p| p[0] >= 2.0), "{:?} enters a cell with a missing corner", line.points);
        }
    }

    fn polygon_area(points: &[GridPoint]) -> f64 {
        let n = points.len();
        (0..n).map(|k| points[k][0] * points[(k + 1) % n][1] - points[(k + 1) % n][0] * points[k][1]).sum::<f64>().abs() / 2.0
    }
}
