//! Occupancy: where ink already is, for placing legends and insets.

use super::canvas::{Rect, SS};

/// A coarse grid over the axes marking cells that hold data.
pub(super) struct Occupancy {
    pub(super) rect: Rect,
    pub(super) cell: f64,
    pub(super) cols: usize,
    pub(super) rows: usize,
    pub(super) cells: Vec<bool>,
}

impl Occupancy {
    pub(super) fn new(rect: Rect, cell: f64) -> Self {
        let cols = (rect.width() / cell).ceil().max(1.0) as usize;
        let rows = (rect.height() / cell).ceil().max(1.0) as usize;
        Self {
            rect,
            cell,
            cols,
            rows,
            cells: vec![false; cols * rows],
        }
    }

    /// Marks a logical point.
    pub(super) fn mark(&mut self, (x, y): (f64, f64)) {
        let c = ((x - self.rect.x0) / self.cell).floor();
        let r = ((y - self.rect.y0) / self.cell).floor();
        if c >= 0.0 && r >= 0.0 && (c as usize) < self.cols && (r as usize) < self.rows {
            self.cells[r as usize * self.cols + c as usize] = true;
        }
    }

    /// Marks a polyline in physical px.
    pub(super) fn mark_path(&mut self, path: &[(f64, f64)]) {
        let to_logical = |p: (f64, f64)| (p.0 / SS, p.1 / SS);
        if let Some(&p) = path.first() {
            self.mark(to_logical(p));
        }
        for w in path.windows(2) {
            let (a, b) = (to_logical(w[0]), to_logical(w[1]));
            let n = ((b.0 - a.0).hypot(b.1 - a.1) / (self.cell / 2.0)).ceil() as usize;
            for k in 1..=n.max(1) {
                let t = k as f64 / n.max(1) as f64;
                self.mark((a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t));
            }
        }
    }

    /// Marks a filled logical rectangle.
    pub(super) fn mark_rect(&mut self, r: Rect) {
        let mut y = r.y0;
        while y <= r.y1 {
            let mut x = r.x0;
            while x <= r.x1 {
                self.mark((x, y));
                x += self.cell / 2.0;
            }
            y += self.cell / 2.0;
        }
    }

    /// Fraction of the cells under `r` that hold data.
    pub(super) fn coverage(&self, r: &Rect) -> f64 {
        let c0 = (((r.x0 - self.rect.x0) / self.cell).floor().max(0.0)) as usize;
        let r0 = (((r.y0 - self.rect.y0) / self.cell).floor().max(0.0)) as usize;
        let c1 = (((r.x1 - self.rect.x0) / self.cell).ceil().max(0.0) as usize).min(self.cols);
        let r1 = (((r.y1 - self.rect.y0) / self.cell).ceil().max(0.0) as usize).min(self.rows);
        let (mut hit, mut all) = (0usize, 0usize);
        for row in r0..r1 {
            for col in c0..c1 {
                all += 1;
                hit += usize::from(self.cells[row * self.cols + col]);
            }
        }
        if all == 0 {
            0.0
        } else {
            hit as f64 / all as f64
        }
    }
}
