//! The knee of an accuracy-against-cost curve, decided by a rule rather than by eye.
//!
//! # The rule
//!
//! 1. The **Pareto front**: the networks sorted by cost, keeping each one whose error is
//!    below that of every cheaper network (a network that a cheaper one matches or beats in
//!    accuracy is dominated and never the knee).
//! 2. Along the front, the **elasticity** of the step from network i to the next, i + 1:
//!
//!    ```text
//!    e_i = ln(error_i / error_{i+1}) / ln(cost_{i+1} / cost_i)
//!    ```
//!
//!    the relative accuracy bought per relative cost (minus the slope in log-log axes).
//!    e_i < 1 means the larger network improves the error by a smaller factor than it
//!    multiplies the cost: the paper's "slight improvement ... marginal compared to the
//!    substantial increase in inference time".
//! 3. The **knee** is the first front network whose step onward has e < 1: every step up to
//!    it paid (e >= 1), the next one does not. If every step pays, the knee is the last
//!    (most accurate) network of the front: no diminishing returns were seen.
//!
//! The rule has no tuning constant; it is invariant to the units of cost and error.

use serde::Serialize;

/// One network's place on the curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KneePoint {
    /// The network.
    pub name: String,
    /// Its cost (multiply-adds per point, or a measured tick time); > 0.
    pub cost: f64,
    /// Its error (Fig. 3 position RMSE, rad); > 0.
    pub error: f64,
}

/// What the rule found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Knee {
    /// The Pareto front, cheapest first.
    pub front: Vec<String>,
    /// The elasticity of each step along the front (one fewer than the front).
    pub elasticities: Vec<f64>,
    /// The knee.
    pub knee: String,
}

/// The knee of `points` by the module's rule; `None` if there are none, or a cost or error is
/// not finite and positive (a rule on logarithms needs both).
pub fn knee(points: &[KneePoint]) -> Option<Knee> {
    if points.is_empty()
        || points
            .iter()
            .any(|p| !(p.cost.is_finite() && p.cost > 0.0 && p.error.is_finite() && p.error > 0.0))
    {
        return None;
    }
    let mut sorted: Vec<&KneePoint> = points.iter().collect();
    // Cheapest first; at equal cost the more accurate first, so it dominates the other.
    sorted.sort_by(|a, b| a.cost.total_cmp(&b.cost).then(a.error.total_cmp(&b.error)));
    let mut front: Vec<&KneePoint> = Vec::new();
    for p in sorted {
        if front.last().is_none_or(|best| p.error < best.error) {
            front.push(p);
        }
    }
    let elasticities: Vec<f64> = front
        .windows(2)
        .map(|w| (w[0].error / w[1].error).ln() / (w[1].cost / w[0].cost).ln())
        .collect();
    let at = elasticities
        .iter()
        .position(|&e| e < 1.0)
        .unwrap_or(front.len() - 1);
    Some(Knee {
        front: front.iter().map(|p| p.name.clone()).collect(),
        elasticities,
        knee: front[at].name.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points(data: &[(&str, f64, f64)]) -> Vec<KneePoint> {
        data.iter()
            .map(|&(name, cost, error)| KneePoint {
                name: name.into(),
                cost,
                error,
            })
            .collect()
    }

    #[test]
    fn the_knee_is_where_returns_start_to_diminish() {
        // Doubling the cost first quarters the error (e = 2), then halves it (e = 1, still
        // pays), then buys 10 % (e = 0.15): the knee is c.
        let p = points(&[
            ("d", 8.0, 0.1125),
            ("a", 1.0, 1.0),
            ("c", 4.0, 0.125),
            ("b", 2.0, 0.25),
        ]);
        let k = knee(&p).unwrap();
        assert_eq!(k.front, ["a", "b", "c", "d"]);
        assert!((k.elasticities[0] - 2.0).abs() < 1e-12);
        assert!((k.elasticities[1] - 1.0).abs() < 1e-12);
        assert!(k.elasticities[2] < 1.0);
        assert_eq!(k.knee, "c");
    }

    #[test]
    fn dominated_points_leave_the_front() {
        // b costs more than a and is less accurate; d ties c's error at a higher cost.
        let p = points(&[
            ("a", 1.0, 0.5),
            ("b", 2.0, 0.6),
            ("c", 3.0, 0.1),
            ("d", 9.0, 0.1),
        ]);
        let k = knee(&p).unwrap();
        assert_eq!(k.front, ["a", "c"]);
        // a -> c: error / 5 for cost x 3, e = ln 5 / ln 3 > 1, and c is the last.
        assert_eq!(k.knee, "c");
    }

    #[test]
    fn the_cheapest_is_the_knee_when_the_first_step_does_not_pay() {
        let p = points(&[("a", 1.0, 1.0), ("b", 4.0, 0.5), ("c", 16.0, 0.1)]);
        let k = knee(&p).unwrap();
        assert_eq!(k.elasticities.len(), 2);
        assert!((k.elasticities[0] - 0.5).abs() < 1e-12);
        assert_eq!(k.knee, "a");
    }

    #[test]
    fn the_rule_is_invariant_to_units() {
        let p = points(&[("a", 1.0, 1.0), ("b", 2.0, 0.3), ("c", 5.0, 0.25)]);
        let scaled: Vec<KneePoint> = p
            .iter()
            .map(|q| KneePoint {
                cost: q.cost * 1e-6,
                error: q.error * 1e3,
                ..q.clone()
            })
            .collect();
        assert_eq!(knee(&p).unwrap().knee, knee(&scaled).unwrap().knee);
        assert_eq!(knee(&p).unwrap().knee, "b");
    }

    #[test]
    fn one_point_or_bad_numbers() {
        let one = knee(&points(&[("a", 3.0, 0.2)])).unwrap();
        assert_eq!((one.front.len(), one.knee.as_str()), (1, "a"));
        assert!(one.elasticities.is_empty());
        assert!(knee(&[]).is_none());
        assert!(knee(&points(&[("a", 0.0, 0.2)])).is_none());
        assert!(knee(&points(&[("a", 1.0, f64::NAN)])).is_none());
    }
}
