//! The aeroelastic roots of a flutter analysis at one velocity, to impose on an identified
//! model (paper 001 §II and §V–VI: the p-k roots "associated to structural modes that have been
//! modified by the unsteady aerodynamic effect" are the known poles of the aeroelastic system).
//!
//! A root between two analysed velocities is interpolated linearly in V, real and imaginary
//! part separately, between the two neighbours of its tracked curve. The curves are tracked by
//! eigenvector correlation, so the neighbours are the same root; the interpolation error is
//! O(ΔV²·|p''|) and vanishes on the grid, where the analysed root is returned as it is.

use faer::c64;

use crate::numerics::Error;

/// The option the errors name (`options.imposed_poles.velocity` in the request).
const VELOCITY: &str = "imposed_poles.velocity";

/// Where `v` falls on the strictly increasing grid: (lower index, weight of the upper one).
fn bracket(velocities: &[f64], v: f64) -> Result<(usize, f64), Error> {
    let (Some(&lo), Some(&hi)) = (velocities.first(), velocities.last()) else {
        return Err(Error::option(
            VELOCITY,
            "the flutter analysis has no velocities",
        ));
    };
    if !(v.is_finite() && v >= lo && v <= hi) {
        return Err(Error::option(
            VELOCITY,
            format!("{v} is outside the analysed velocities [{lo}, {hi}]"),
        ));
    }
    // the last interval closes on `hi`; every other one is [v_i, v_{i+1})
    let i = velocities
        .windows(2)
        .position(|w| v < w[1])
        .unwrap_or(velocities.len().saturating_sub(2));
    if velocities.len() == 1 {
        return Ok((0, 0.0));
    }
    let (a, b) = (velocities[i], velocities[i + 1]);
    Ok((i, (v - a) / (b - a)))
}

/// The root of each curve at `v`, each curve holding one root per velocity (None where the
/// analysis gave no oscillating root, e.g. a real one whose value the curve does not keep).
/// `names[k]` names curve k in errors.
pub fn roots_at_velocity(
    velocities: &[f64],
    curves: &[Vec<Option<c64>>],
    names: &[usize],
    v: f64,
) -> Result<Vec<c64>, Error> {
    let (i, t) = bracket(velocities, v)?;
    curves
        .iter()
        .zip(names)
        .map(|(curve, &mode)| {
            let at = |j: usize| curve.get(j).copied().flatten();
            // on the grid only the root there is read
            // (on the grid, a + (a − a)·t is a exactly)
            let ends = if t == 0.0 {
                (at(i), at(i))
            } else if t == 1.0 {
                (at(i + 1), at(i + 1))
            } else {
                (at(i), at(i + 1))
            };
            match ends {
                (Some(a), Some(b)) => Ok(a + (b - a) * t),
                _ => Err(Error::option(
                    VELOCITY,
                    format!(
                        "mode {mode} has no oscillating root (or no finite one) at the analysed \
                         velocities around {v}: its value cannot be imposed; choose other \
                         `modes` or another velocity"
                    ),
                )),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(roots: &[(f64, f64)]) -> Vec<Option<c64>> {
        roots
            .iter()
            .map(|&(re, im)| Some(c64::new(re, im)))
            .collect()
    }

    #[test]
    fn on_the_grid_the_analysed_root_and_between_the_linear_interpolant() {
        let v = [10.0, 20.0, 40.0];
        let curves = vec![curve(&[(-1.0, 10.0), (-0.5, 12.0), (0.5, 11.0)])];
        let at = |x: f64| roots_at_velocity(&v, &curves, &[0], x).unwrap()[0];
        assert_eq!(at(20.0), c64::new(-0.5, 12.0));
        assert_eq!(at(40.0), c64::new(0.5, 11.0));
        assert_eq!(at(10.0), c64::new(-1.0, 10.0));
        let mid = at(30.0);
        assert!((mid - c64::new(0.0, 11.5)).norm() < 1e-14, "{mid:?}");
        let quarter = at(12.5);
        assert!((quarter - c64::new(-0.875, 10.5)).norm() < 1e-14);
    }

    #[test]
    fn outside_the_range_and_missing_roots_name_the_velocity() {
        let v = [10.0, 20.0];
        let mut curves = vec![curve(&[(-1.0, 10.0), (-0.5, 12.0)])];
        for x in [9.99, 20.01, f64::NAN] {
            let e = roots_at_velocity(&v, &curves, &[0], x).unwrap_err();
            assert!(matches!(&e, Error::InvalidOption { option, .. } if option == VELOCITY));
        }
        curves[0][1] = None;
        assert!(roots_at_velocity(&v, &curves, &[3], 10.0).is_ok());
        let e = roots_at_velocity(&v, &curves, &[3], 15.0).unwrap_err();
        assert!(e.to_string().contains("mode 3"), "{e}");
    }

    #[test]
    fn one_velocity_is_a_grid_of_one_point() {
        let curves = vec![curve(&[(-1.0, 10.0)])];
        assert_eq!(
            roots_at_velocity(&[5.0], &curves, &[0], 5.0).unwrap()[0],
            c64::new(-1.0, 10.0)
        );
        assert!(roots_at_velocity(&[5.0], &curves, &[0], 5.1).is_err());
    }
}
