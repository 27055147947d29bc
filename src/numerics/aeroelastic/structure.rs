//! The structure of an aeroelastic model: generalized mass, damping and stiffness matrices in
//! the aerodynamic model's first n_s coordinates (paper 000 eq. 1; NASTRAN's MHH, BHH, KHH).

use faer::Mat;

use crate::numerics::Error;

/// Relative asymmetry of the mass matrix above which it is refused: a few ulps of its
/// largest entry per row and column, as left by a solver that symmetrizes in floating point.
const SYMMETRY_TOLERANCE: f64 = 1e-10;

/// M ü + C u̇ + K u = generalized forces, with the generalized force of the aerodynamic model
/// q · diag(output_scale) · Q(ik) · u (NASTRAN's QHH convention).
#[derive(Debug, Clone)]
pub struct Structure {
    pub mass: Mat<f64>,
    pub damping: Mat<f64>,
    pub stiffness: Mat<f64>,
    /// one factor per aerodynamic output (generalized forces first, then loads)
    pub output_scale: Vec<f64>,
}

/// What the caller gives: `damping_ratios` adds 2ζᵢ√(kᵢᵢmᵢᵢ) on the diagonal (modal coordinates,
/// so M and K must then be diagonal), on top of `damping` when both are given.
#[derive(Debug, Clone)]
pub struct StructureInput {
    pub mass: Mat<f64>,
    pub stiffness: Mat<f64>,
    pub damping: Option<Mat<f64>>,
    pub damping_ratios: Option<Vec<f64>>,
    pub output_scale: Option<Vec<f64>>,
}

impl Structure {
    /// Validate against an aerodynamic model (or dataset) with `n_outputs` × `n_inputs`.
    /// Errors name the option field (`structure.mass`, …).
    pub fn new(
        input: StructureInput,
        n_outputs: usize,
        n_inputs: usize,
    ) -> Result<Structure, Error> {
        let n = input.mass.nrows();
        check_square("structure.mass", &input.mass, n)?;
        check_square("structure.stiffness", &input.stiffness, n)?;
        if n == 0 {
            return Err(Error::option(
                "structure.mass",
                "must have at least one row",
            ));
        }
        if n > n_outputs || n > n_inputs {
            return Err(Error::option(
                "structure.mass",
                format!(
                    "is {n} × {n} but the aerodynamic model has {n_outputs} outputs and \
                     {n_inputs} inputs: the structure's coordinates are its first inputs and \
                     outputs"
                ),
            ));
        }
        check_symmetric_positive_definite(&input.mass)?;
        let mut damping = match input.damping {
            Some(c) => {
                check_square("structure.damping", &c, n)?;
                c
            }
            None => Mat::zeros(n, n),
        };
        if let Some(ratios) = &input.damping_ratios {
            add_modal_damping(&mut damping, &input.mass, &input.stiffness, ratios)?;
        }
        let output_scale = match input.output_scale {
            None => vec![1.0; n_outputs],
            Some(s) if s.len() == n_outputs => s,
            Some(mut s) if s.len() == n => {
                s.resize(n_outputs, 1.0);
                s
            }
            Some(s) => {
                return Err(Error::option(
                    "structure.output_scale",
                    format!(
                        "has {} entries: give one per generalized force ({n}) or one per \
                         aerodynamic output ({n_outputs})",
                        s.len()
                    ),
                ))
            }
        };
        if output_scale.iter().any(|x| !x.is_finite()) {
            return Err(Error::option("structure.output_scale", "must be finite"));
        }
        Ok(Structure {
            mass: input.mass,
            damping,
            stiffness: input.stiffness,
            output_scale,
        })
    }

    pub fn size(&self) -> usize {
        self.mass.nrows()
    }
}

fn check_square(field: &str, m: &Mat<f64>, n: usize) -> Result<(), Error> {
    if m.nrows() != n || m.ncols() != n {
        return Err(Error::option(
            field,
            format!(
                "is {} × {}, expected {n} × {n} (the mass matrix's size)",
                m.nrows(),
                m.ncols()
            ),
        ));
    }
    let finite = (0..n).all(|j| m.col(j).iter().all(|x| x.is_finite()));
    if !finite {
        return Err(Error::option(field, "has non-finite entries"));
    }
    Ok(())
}

/// A mass matrix is symmetric positive definite: its Cholesky factorization exists.
fn check_symmetric_positive_definite(m: &Mat<f64>) -> Result<(), Error> {
    let n = m.nrows();
    let scale = m.norm_max();
    for i in 0..n {
        for j in 0..i {
            if (m[(i, j)] - m[(j, i)]).abs() > SYMMETRY_TOLERANCE * scale {
                return Err(Error::option(
                    "structure.mass",
                    format!("is not symmetric: entries ({i}, {j}) and ({j}, {i}) differ"),
                ));
            }
        }
    }
    if m.llt(faer::Side::Lower).is_err() {
        return Err(Error::option(
            "structure.mass",
            "is not positive definite (its Cholesky factorization fails)",
        ));
    }
    Ok(())
}

fn add_modal_damping(
    damping: &mut Mat<f64>,
    mass: &Mat<f64>,
    stiffness: &Mat<f64>,
    ratios: &[f64],
) -> Result<(), Error> {
    let n = mass.nrows();
    if ratios.len() != n {
        return Err(Error::option(
            "structure.damping_ratios",
            format!(
                "has {} entries, expected one per coordinate ({n})",
                ratios.len()
            ),
        ));
    }
    if ratios.iter().any(|z| !z.is_finite()) {
        return Err(Error::option("structure.damping_ratios", "must be finite"));
    }
    let off_diagonal = |m: &Mat<f64>| (0..n).any(|i| (0..n).any(|j| i != j && m[(i, j)] != 0.0));
    if off_diagonal(mass) || off_diagonal(stiffness) {
        return Err(Error::option(
            "structure.damping_ratios",
            "are modal damping ratios: they need diagonal mass and stiffness matrices (modal \
             coordinates); give a `damping` matrix otherwise",
        ));
    }
    for (i, zeta) in ratios.iter().enumerate() {
        let k = stiffness[(i, i)].max(0.0);
        damping[(i, i)] += 2.0 * zeta * (k * mass[(i, i)]).sqrt();
    }
    Ok(())
}

/// A structural root in vacuo with its mode shape φ (M p² + C p + K)φ = 0.
#[derive(Debug, Clone)]
pub struct VacuumMode {
    pub p: faer::c64,
    pub shape: Vec<faer::c64>,
}

impl Structure {
    /// One root per coordinate of the structure alone, Im p ≥ 0, from the first-order form
    /// [[0, I], [−M⁻¹K, −M⁻¹C]]: the n_s roots of largest imaginary part (the upper member of
    /// every oscillating pair, then real roots of overdamped or rigid modes), listed by
    /// ascending frequency as NASTRAN numbers its modes.
    pub fn vacuum_modes(&self) -> Result<Vec<VacuumMode>, Error> {
        use faer::linalg::solvers::Solve;
        let n = self.size();
        let lu = self.mass.full_piv_lu();
        let mk = lu.solve(&self.stiffness);
        let mc = lu.solve(&self.damping);
        let a = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => 0.0,
            (true, false) => (j - n == i) as u8 as f64,
            (false, true) => -mk[(i - n, j)],
            (false, false) => -mc[(i - n, j - n)],
        });
        let eigen = a
            .eigen()
            .map_err(|_| Error::NoConvergence("eigenvalues of the structure in vacuo"))?;
        let values: Vec<faer::c64> = (0..2 * n).map(|k| eigen.S()[k]).collect();
        let mut order: Vec<usize> = (0..2 * n).collect();
        order.sort_by(|&x, &y| values[y].im.total_cmp(&values[x].im));
        order.truncate(n);
        order.reverse();
        Ok(order
            .into_iter()
            .map(|k| VacuumMode {
                p: faer::c64::new(values[k].re, values[k].im.max(0.0)),
                shape: (0..n).map(|i| eigen.U()[(i, k)]).collect(),
            })
            .collect())
    }
}
