//! One-dimensional search: golden-section refinement of a bracketed minimum, used wherever a
//! sampled angle is refined between its neighbouring samples (the table angle of a degenerate
//! family, the peak of `w` between grid tilts, the tilt of the best downhand angle).

/// `(√5 − 1)/2`: the golden section's shrink factor per iteration.
const RATIO: f64 = 0.618_033_988_749_894_9;

/// Golden-section search of `f` over `[low, high]` for `iterations` iterations; `value` maps a
/// result to the number minimised (∞ for a failed evaluation). Returns the best result of every
/// evaluation (the first on ties). The bracket shrinks to `0.618^iterations` of its width; on a
/// unimodal `value` the best result is within that of the minimum.
pub(crate) fn golden_section_min<T: Clone>(
    (mut low, mut high): (f64, f64),
    iterations: usize,
    mut f: impl FnMut(f64) -> T,
    value: impl Fn(&T) -> f64,
) -> T {
    let mut left = high - RATIO * (high - low);
    let mut right = low + RATIO * (high - low);
    let (mut at_left, mut at_right) = (f(left), f(right));
    let mut best = if value(&at_right) < value(&at_left) { at_right.clone() } else { at_left.clone() };
    for _ in 0..iterations {
        let evaluated = if value(&at_left) <= value(&at_right) {
            (high, right, at_right) = (right, left, at_left);
            left = high - RATIO * (high - low);
            at_left = f(left);
            &at_left
        } else {
            (low, left, at_left) = (left, right, at_right);
            right = low + RATIO * (high - low);
            at_right = f(right);
            &at_right
        };
        if value(evaluated) < value(&best) {
            best = evaluated.clone();
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::golden_section_min;

    #[test]
    fn finds_a_parabola_s_vertex_to_the_bracket_it_promises() {
        for (vertex, iterations) in [(0.3, 16), (0.9, 30), (-0.25, 8)] {
            let mut evaluations = 0;
            let best = golden_section_min(
                (-1.0, 1.0),
                iterations,
                |x| {
                    evaluations += 1;
                    (x, (x - vertex) * (x - vertex))
                },
                |&(_, v)| v,
            );
            let width = 2.0 * 0.618_033_988_749_895f64.powi(iterations as i32);
            assert!((best.0 - vertex).abs() <= width, "{vertex}: {best:?}");
            assert_eq!(evaluations, iterations + 2);
        }
    }

    #[test]
    fn keeps_the_best_evaluation_even_when_it_leaves_the_bracket() {
        // Not unimodal: a narrow dip near the left end that the first left point hits; the
        // search then shrinks toward the broad minimum at the right, but returns the dip.
        let left = 1.0 - 0.618_033_988_749_895;
        let f = |x: f64| if (x - left).abs() < 1e-9 { -10.0 } else { (x - 0.9) * (x - 0.9) };
        let best = golden_section_min((0.0, 1.0), 20, |x| (x, f(x)), |&(_, v)| v);
        assert_eq!(best.1, -10.0);
        // A failed evaluation (∞) never wins.
        let best = golden_section_min((0.0, 1.0), 5, |x| if x < 0.5 { None } else { Some(x) }, |v| v.map_or(f64::INFINITY, |x| x));
        assert!(best.is_some_and(|x| x >= 0.5));
    }
}
