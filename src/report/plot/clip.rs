//! Series geometry: data mapped to physical pixels, broken at non-finite values, clipped to the
//! axes (Liang-Barsky) and decimated to the extremes of each pixel column.

use super::canvas::{Rect, SS};
use super::ticks::Frame;

/// The visible polylines of a series in physical px: broken at non-finite points, clipped to
/// `clip` (physical), reduced to at most four points per physical pixel column.
pub(super) fn series_paths(
    x: &[f64],
    y: &[f64],
    frame: &Frame,
    clip: &Rect,
) -> Vec<Vec<(f64, f64)>> {
    let mut paths = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    let finish = |current: &mut Vec<(f64, f64)>, paths: &mut Vec<Vec<(f64, f64)>>| {
        if !current.is_empty() {
            paths.push(decimate(std::mem::take(current)));
        }
    };
    for (&xi, &yi) in x.iter().zip(y) {
        let (px, py) = frame.pixel(xi, yi);
        let p = (px * SS, py * SS);
        if !(p.0.is_finite() && p.1.is_finite()) {
            finish(&mut current, &mut paths);
            prev = None;
            continue;
        }
        match prev {
            None => {
                if clip.contains(p) {
                    current.push(p);
                }
            }
            Some(a) => match clip_segment(a, p, clip) {
                Some((ca, cb, a_inside, b_inside)) => {
                    if !a_inside || current.is_empty() {
                        finish(&mut current, &mut paths);
                        current.push(ca);
                    }
                    current.push(cb);
                    if !b_inside {
                        finish(&mut current, &mut paths);
                    }
                }
                None => finish(&mut current, &mut paths),
            },
        }
        prev = Some(p);
    }
    finish(&mut current, &mut paths);
    paths
}

/// Liang-Barsky clipping of segment a-b to `r`: the clipped ends, and whether each end was
/// kept unchanged.
#[allow(clippy::type_complexity)]
pub(super) fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    r: &Rect,
) -> Option<((f64, f64), (f64, f64), bool, bool)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - r.x0),
        (dx, r.x1 - a.0),
        (-dy, a.1 - r.y0),
        (dy, r.y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    Some((at(t0), at(t1), t0 == 0.0, t1 == 1.0))
}

/// Keeps, of each run of consecutive points in one physical pixel column, the first, the
/// lowest, the highest and the last (in their original order): what the full polyline covers
/// in that column.
pub(super) fn decimate(path: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if path.len() < 8 {
        return path;
    }
    let mut out = Vec::with_capacity(path.len().min(4096));
    let mut i = 0;
    while i < path.len() {
        let col = path[i].0.floor();
        let mut j = i;
        while j + 1 < path.len() && path[j + 1].0.floor() == col {
            j += 1;
        }
        if j - i < 4 {
            out.extend_from_slice(&path[i..=j]);
        } else {
            let run = &path[i..=j];
            let (mut lo, mut hi) = (0, 0);
            for (k, p) in run.iter().enumerate() {
                if p.1 < run[lo].1 {
                    lo = k;
                }
                if p.1 > run[hi].1 {
                    hi = k;
                }
            }
            let (first, second) = if lo < hi { (lo, hi) } else { (hi, lo) };
            out.push(run[0]);
            for k in [first, second] {
                if k != 0 && k != run.len() - 1 {
                    out.push(run[k]);
                }
            }
            out.push(run[run.len() - 1]);
        }
        i = j + 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot::ticks::Scale;

    #[test]
    fn decimation_keeps_each_columns_extremes() {
        // 1000 points zig-zagging inside 10 pixel columns.
        let path: Vec<(f64, f64)> = (0..1000)
            .map(|i| {
                (
                    i as f64 / 100.0,
                    if i % 2 == 0 {
                        0.0
                    } else {
                        50.0 + (i % 7) as f64
                    },
                )
            })
            .collect();
        let d = decimate(path.clone());
        assert!(d.len() <= 40, "{}", d.len());
        for col in 0..10 {
            let orig: Vec<_> = path.iter().filter(|p| p.0.floor() == col as f64).collect();
            let kept: Vec<_> = d.iter().filter(|p| p.0.floor() == col as f64).collect();
            let ext = |v: &[&(f64, f64)]| {
                v.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                        (a.min(p.1), b.max(p.1))
                    })
            };
            assert_eq!(ext(&orig), ext(&kept), "column {col}");
            assert_eq!(orig.first(), kept.first());
            assert_eq!(orig.last(), kept.last());
        }
    }

    #[test]
    fn clipping_keeps_the_inside_part() {
        let r = Rect::new(0.0, 0.0, 10.0, 10.0);
        let (a, b, ai, bi) = clip_segment((-5.0, 5.0), (5.0, 5.0), &r).unwrap();
        assert_eq!((a, b, ai, bi), ((0.0, 5.0), (5.0, 5.0), false, true));
        assert!(clip_segment((-5.0, -5.0), (-1.0, 20.0), &r).is_none());
        // A series crossing out and back in makes two paths.
        let frame = Frame {
            rect: Rect::new(0.0, 0.0, 100.0, 100.0),
            sx: Scale {
                lo: 0.0,
                hi: 4.0,
                log: false,
            },
            sy: Scale {
                lo: 0.0,
                hi: 1.0,
                log: false,
            },
        };
        let paths = series_paths(
            &[0.0, 1.0, 2.0, 3.0, 4.0],
            &[0.5, 0.5, 5.0, 0.5, 0.5],
            &frame,
            &frame.rect.scaled(SS),
        );
        assert_eq!(paths.len(), 2);
    }
}
