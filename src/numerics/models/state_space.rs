//! Real state-space models H(s) = C (sE − A)⁻¹ B + D + D1 s + D2 s² (API.md conventions) and
//! the descriptor realizations (E, A, B, C) that the Loewner framework produces.

use faer::{c64, Mat};

use crate::numerics::Error;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    Ode,
    Descriptor,
}

impl Form {
    pub fn as_str(self) -> &'static str {
        match self {
            Form::Ode => "ode",
            Form::Descriptor => "descriptor",
        }
    }
}

/// Continuous time (s) or discrete time (z) with a sampling time in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeDomain {
    Continuous,
    Discrete { sampling_time: f64 },
}

impl TimeDomain {
    pub fn as_str(self) -> &'static str {
        match self {
            TimeDomain::Continuous => "continuous",
            TimeDomain::Discrete { .. } => "discrete",
        }
    }

    pub fn sampling_time(self) -> Option<f64> {
        match self {
            TimeDomain::Continuous => None,
            TimeDomain::Discrete { sampling_time } => Some(sampling_time),
        }
    }
}

#[derive(Debug, Clone)]
pub struct StateSpace {
    /// None is the identity (ODE form)
    pub e: Option<Mat<f64>>,
    pub a: Mat<f64>,
    pub b: Mat<f64>,
    pub c: Mat<f64>,
    pub d: Mat<f64>,
    /// None is zero
    pub d1: Option<Mat<f64>>,
    pub d2: Option<Mat<f64>>,
}

/// Bytes of a real matrix's entries.
pub fn matrix_bytes(m: &Mat<f64>) -> u64 {
    (m.nrows() * m.ncols() * std::mem::size_of::<f64>()) as u64
}

impl StateSpace {
    /// Bytes of its matrices' entries (what holding it costs, for cache bounds).
    pub fn heap_bytes(&self) -> u64 {
        let optional = |m: &Option<Mat<f64>>| m.as_ref().map_or(0, matrix_bytes);
        matrix_bytes(&self.a)
            + matrix_bytes(&self.b)
            + matrix_bytes(&self.c)
            + matrix_bytes(&self.d)
            + optional(&self.e)
            + optional(&self.d1)
            + optional(&self.d2)
    }

    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    pub fn n_outputs(&self) -> usize {
        self.c.nrows()
    }

    pub fn n_inputs(&self) -> usize {
        self.b.ncols()
    }

    pub fn is_descriptor(&self) -> bool {
        self.e.is_some()
    }

    /// An ODE-form model without polynomial part as a descriptor model with E = I.
    pub fn as_descriptor(&self) -> Result<StateSpace, Error> {
        let nonzero = |m: &Option<Mat<f64>>| m.as_ref().is_some_and(|m| m.norm_max() != 0.0);
        if nonzero(&self.d1) || nonzero(&self.d2) {
            return Err(Error::option(
                "form",
                "this model has a polynomial part (D1, D2); its descriptor form is not available",
            ));
        }
        let mut ss = self.clone();
        if ss.e.is_none() {
            ss.e = Some(Mat::identity(ss.order(), ss.order()));
        }
        ss.d1 = None;
        ss.d2 = None;
        Ok(ss)
    }
}

/// A descriptor realization H(s) = C (sE − A)⁻¹ B.
#[derive(Debug, Clone)]
pub struct Descriptor {
    pub e: Mat<f64>,
    pub a: Mat<f64>,
    pub b: Mat<f64>,
    pub c: Mat<f64>,
}

impl Descriptor {
    /// The pencil was built in x = s/scale: xE − A is s(E/scale) − A, with D = 0.
    pub fn into_physical(self, scale: f64) -> StateSpace {
        let (n_y, n_u) = (self.c.nrows(), self.b.ncols());
        StateSpace {
            e: Some(&self.e * faer::Scale(1.0 / scale)),
            a: self.a,
            b: self.b,
            c: self.c,
            d: Mat::zeros(n_y, n_u),
            d1: None,
            d2: None,
        }
    }
}

/// H(s) of a complex matrix pair, shared by evaluators and tests: C X + D + D1 s + D2 s².
pub fn add_polynomial(
    h: &mut Mat<c64>,
    s: c64,
    d: &Mat<f64>,
    d1: Option<&Mat<f64>>,
    d2: Option<&Mat<f64>>,
) {
    for i in 0..h.nrows() {
        for j in 0..h.ncols() {
            let mut z = h[(i, j)] + d[(i, j)];
            if let Some(d1) = d1 {
                z += s * d1[(i, j)];
            }
            if let Some(d2) = d2 {
                z += s * s * d2[(i, j)];
            }
            h[(i, j)] = z;
        }
    }
}
