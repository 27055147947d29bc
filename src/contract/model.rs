//! Models as the contract sees them: what a `realize` job or `POST /v1/models` produces, how it
//! is persisted (serde), and its instances — one realization at one Mach in one form — that
//! answer `state-space` and `evaluate`.

use faer::{c64, Mat};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::contract::dataset::Dataset;
use crate::contract::matrix::{finite_number, matrix_json, number, read_matrix};
use crate::contract::options::{
    check_against_dataset, parse_realize_options, resolved_options_json, ParametricMethod,
    RealizeOptions,
};
use crate::contract::problem::Errors;
use crate::contract::Problem;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::poles::descriptor_poles;
use crate::numerics::models::stability::is_stable;
use crate::numerics::models::state_space::Descriptor;
use crate::numerics::parametric::{Instance as ParametricInstance, Method, ParametricModel};
use crate::numerics::{self, Form, FrequencyUnit, Monitor, StateSpace};

/// Singular values beyond this many carry no information for choosing an order.
const REPORTED_SINGULAR_VALUES: usize = 200;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StoredModel {
    pub name: String,
    pub time: String,
    pub sampling_time: Option<f64>,
    pub frequency_unit: String,
    pub inputs: Option<Vec<String>>,
    pub outputs: Option<Vec<String>>,
    /// the form the model was built in
    pub form: String,
    pub quality: Option<Value>,
    pub realizations: Realizations,
}

// one value per stored model: the size difference of the variants costs nothing worth boxing
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Realizations {
    StateSpace {
        ode: Option<MatrixSet>,
        descriptor: Option<MatrixSet>,
    },
    Parametric(Box<ParametricSet>),
}

/// A state space as stored: dimensions explicit so that empty matrices round-trip.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MatrixSet {
    pub n_states: usize,
    pub n_outputs: usize,
    pub n_inputs: usize,
    pub e: Option<Vec<f64>>,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub d: Vec<f64>,
    pub d1: Option<Vec<f64>>,
    pub d2: Option<Vec<f64>>,
}

fn flat(m: &Mat<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| m[(i, j)])
        .collect()
}

fn unflat(values: &[f64], rows: usize, cols: usize) -> Result<Mat<f64>, Problem> {
    if values.len() != rows * cols {
        return Err(Problem::new(
            500,
            "corrupt model",
            "stored matrix has the wrong size",
        ));
    }
    Ok(Mat::from_fn(rows, cols, |i, j| values[i * cols + j]))
}

impl MatrixSet {
    pub fn from_state_space(ss: &StateSpace) -> Self {
        MatrixSet {
            n_states: ss.order(),
            n_outputs: ss.n_outputs(),
            n_inputs: ss.n_inputs(),
            e: ss.e.as_ref().map(flat),
            a: flat(&ss.a),
            b: flat(&ss.b),
            c: flat(&ss.c),
            d: flat(&ss.d),
            d1: ss.d1.as_ref().map(flat),
            d2: ss.d2.as_ref().map(flat),
        }
    }

    pub fn to_state_space(&self) -> Result<StateSpace, Problem> {
        let (n, p, m) = (self.n_states, self.n_outputs, self.n_inputs);
        let optional = |v: &Option<Vec<f64>>, r, c| v.as_ref().map(|v| unflat(v, r, c)).transpose();
        Ok(StateSpace {
            e: optional(&self.e, n, n)?,
            a: unflat(&self.a, n, n)?,
            b: unflat(&self.b, n, m)?,
            c: unflat(&self.c, p, n)?,
            d: unflat(&self.d, p, m)?,
            d1: optional(&self.d1, p, m)?,
            d2: optional(&self.d2, p, m)?,
        })
    }
}

/// Runs a `realize` job on a validated dataset (the CPU-heavy step).
pub fn run_realize(
    dataset: &Dataset,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<StoredModel, numerics::Error> {
    check_against_dataset(options, dataset.parameter.is_some())
        .map_err(|p| numerics::Error::option("parametric", p.detail))?;
    if let Some(method) = options.parametric {
        return run_parametric(dataset, options, method, monitor);
    }
    let model = numerics::realize(&dataset.data, &options.engine, monitor)?;
    let q = &model.quality;
    let quality = json!({
        "normalized_error": number(q.normalized_error),
        "max_abs_error": number(q.max_abs_error),
        "singular_values": q.singular_values.iter().take(REPORTED_SINGULAR_VALUES).map(|&s| number(s)).collect::<Vec<_>>(),
        "stable": q.stable,
    });
    let realizations = Realizations::StateSpace {
        ode: Some(MatrixSet::from_state_space(&model.state_space(Form::Ode))),
        descriptor: Some(MatrixSet::from_state_space(&model.descriptor)),
    };
    Ok(StoredModel::realized(
        dataset,
        model.form,
        quality,
        realizations,
    ))
}

impl StoredModel {
    /// A model realized from `dataset`: continuous-time, in the dataset's variable and names.
    fn realized(dataset: &Dataset, form: Form, quality: Value, realizations: Realizations) -> Self {
        StoredModel {
            name: dataset.name.clone(),
            time: "continuous".to_string(),
            sampling_time: None,
            frequency_unit: dataset.frequency_unit.as_str().to_string(),
            inputs: dataset.inputs.clone(),
            outputs: dataset.outputs.clone(),
            form: form.as_str().to_string(),
            quality: Some(quality),
            realizations,
        }
    }

    /// Validates the body of `POST /v1/models`.
    pub fn import(v: &Value) -> Result<StoredModel, Problem> {
        import_model(v)
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn kind(&self) -> &'static str {
        match self.realizations {
            Realizations::StateSpace { .. } => "state_space",
            Realizations::Parametric(_) => "parametric",
        }
    }

    pub fn time(&self) -> &str {
        &self.time
    }

    pub fn sampling_time(&self) -> Option<f64> {
        self.sampling_time
    }

    pub fn frequency_unit(&self) -> &str {
        &self.frequency_unit
    }

    pub fn form(&self) -> &str {
        &self.form
    }

    fn built(&self) -> &MatrixSet {
        let Realizations::StateSpace { ode, descriptor } = &self.realizations else {
            return &EMPTY;
        };
        let (first, second) = if self.form == "ode" {
            (ode, descriptor)
        } else {
            (descriptor, ode)
        };
        first.as_ref().or(second.as_ref()).unwrap_or(&EMPTY)
    }

    pub fn order(&self) -> usize {
        match &self.realizations {
            Realizations::Parametric(p) => p.order,
            _ => self.built().n_states,
        }
    }

    pub fn n_inputs(&self) -> usize {
        match &self.realizations {
            Realizations::Parametric(p) => p.n_inputs,
            _ => self.built().n_inputs,
        }
    }

    pub fn n_outputs(&self) -> usize {
        match &self.realizations {
            Realizations::Parametric(p) => p.n_outputs,
            _ => self.built().n_outputs,
        }
    }

    pub fn mach_range(&self) -> Option<[f64; 2]> {
        match &self.realizations {
            Realizations::Parametric(p) => Some([p.mach[0], p.mach[p.mach.len() - 1]]),
            _ => None,
        }
    }

    pub fn quality_json(&self) -> Option<Value> {
        self.quality.clone()
    }

    /// One realization of this model at `mach` in `form` (default: the built form).
    pub fn instantiate(&self, mach: Option<f64>, form: Option<&str>) -> Result<Instance, Problem> {
        let form = match form.unwrap_or(&self.form) {
            "ode" => Form::Ode,
            "descriptor" => Form::Descriptor,
            _ => {
                return Err(Problem::invalid_field(
                    "form",
                    "must be \"ode\" or \"descriptor\"",
                ))
            }
        };
        if let Realizations::Parametric(set) = &self.realizations {
            let Some(mach) = mach else {
                return Err(Problem::invalid_field(
                    "mach",
                    "is required for a parametric model",
                ));
            };
            let ss = set.instantiate(mach)?.state_space(form);
            return Instance::new(self, Some(mach), form, ss);
        }
        if mach.is_some() {
            return Err(Problem::invalid_field(
                "mach",
                "this model is not parametric: omit `mach`",
            ));
        }
        let ss = self.state_space_in(form)?;
        Instance::new(self, None, form, ss)
    }

    fn state_space_in(&self, form: Form) -> Result<StateSpace, Problem> {
        let Realizations::StateSpace { ode, descriptor } = &self.realizations else {
            return Err(Problem::new(
                500,
                "corrupt model",
                "a parametric model needs a Mach value",
            ));
        };
        match (form, ode, descriptor) {
            (Form::Ode, Some(set), _) => set.to_state_space(),
            (Form::Descriptor, _, Some(set)) => set.to_state_space(),
            (Form::Descriptor, Some(set), None) => ode_as_descriptor(set.to_state_space()?),
            (Form::Ode, None, _) => Err(Problem::invalid_field(
                "form",
                "this model was imported in descriptor form; its ODE form is not available",
            )),
            (Form::Descriptor, None, None) => {
                Err(Problem::new(500, "corrupt model", "no realization stored"))
            }
        }
    }
}

static EMPTY: MatrixSet = MatrixSet {
    n_states: 0,
    n_outputs: 0,
    n_inputs: 0,
    e: None,
    a: Vec::new(),
    b: Vec::new(),
    c: Vec::new(),
    d: Vec::new(),
    d1: None,
    d2: None,
};

/// An ODE-form model is a descriptor model with E = I when it has no polynomial part.
fn ode_as_descriptor(mut ss: StateSpace) -> Result<StateSpace, Problem> {
    let nonzero = |m: &Option<Mat<f64>>| m.as_ref().is_some_and(|m| m.norm_max() != 0.0);
    if nonzero(&ss.d1) || nonzero(&ss.d2) {
        return Err(Problem::invalid_field(
            "form",
            "this imported model has a polynomial part (D1, D2); its descriptor form is not available",
        ));
    }
    ss.e = Some(Mat::identity(ss.order(), ss.order()));
    ss.d1 = None;
    ss.d2 = None;
    Ok(ss)
}

/// A model at one Mach in one form, with its evaluator built once.
pub struct Instance {
    mach: Option<f64>,
    form: Form,
    time: String,
    sampling_time: Option<f64>,
    unit: FrequencyUnit,
    inputs: Option<Vec<String>>,
    outputs: Option<Vec<String>>,
    quality: Option<Value>,
    state_space: StateSpace,
    evaluator: Evaluator,
    poles: Vec<c64>,
}

impl Instance {
    fn new(
        model: &StoredModel,
        mach: Option<f64>,
        form: Form,
        ss: StateSpace,
    ) -> Result<Self, Problem> {
        let unit = FrequencyUnit::parse(&model.frequency_unit)
            .ok_or_else(|| Problem::new(500, "corrupt model", "unknown frequency unit"))?;
        let poles = match &ss.e {
            None => ss.a.eigenvalues().unwrap_or_default(),
            Some(_) => descriptor_poles(&ss).unwrap_or_default(),
        };
        Ok(Instance {
            mach,
            form,
            time: model.time.clone(),
            sampling_time: model.sampling_time,
            unit,
            inputs: model.inputs.clone(),
            outputs: model.outputs.clone(),
            quality: model.quality.clone(),
            evaluator: Evaluator::from_state_space(&ss),
            state_space: ss,
            poles,
        })
    }

    fn discrete(&self) -> bool {
        self.time == "discrete"
    }

    pub fn stable(&self) -> bool {
        if self.discrete() {
            self.poles.iter().all(|p| p.norm() < 1.0)
        } else {
            is_stable(&self.poles)
        }
    }

    /// The body of `GET /v1/models/{id}/state-space`.
    pub fn state_space_json(&self, model_id: &str) -> Value {
        let ss = &self.state_space;
        let optional = |m: &Option<Mat<f64>>| m.as_ref().map_or(Value::Null, matrix_json);
        let (d1, d2) = match self.form {
            Form::Ode => (optional(&ss.d1), optional(&ss.d2)),
            Form::Descriptor => (Value::Null, Value::Null),
        };
        json!({
            "model_id": model_id,
            "mach": self.mach,
            "time": self.time,
            "sampling_time": self.sampling_time,
            "frequency_unit": self.unit.as_str(),
            "form": self.form.as_str(),
            "order": ss.order(),
            "inputs": self.inputs,
            "outputs": self.outputs,
            "E": optional(&ss.e),
            "A": matrix_json(&ss.a),
            "B": matrix_json(&ss.b),
            "C": matrix_json(&ss.c),
            "D": matrix_json(&ss.d),
            "D1": d1,
            "D2": d2,
            "poles": {
                "re": self.poles.iter().map(|p| number(p.re)).collect::<Vec<_>>(),
                "im": self.poles.iter().map(|p| number(p.im)).collect::<Vec<_>>(),
            },
            "stable": self.stable(),
        })
    }

    /// The state-space body with the model's quality block (the command line's output).
    pub fn state_space_with_quality_json(&self, model_id: Option<&str>) -> Value {
        let mut v = self.state_space_json(model_id.unwrap_or(""));
        v["model_id"] = model_id.map_or(Value::Null, |id| Value::String(id.to_string()));
        v["quality"] = self.quality.clone().unwrap_or(Value::Null);
        v
    }

    /// Body and response of `POST /v1/models/{id}/evaluate`.
    pub fn evaluate_json(&self, request: &Value) -> Result<Value, Problem> {
        let (frequencies, unit) = self.evaluation_request(request)?;
        let factor = self.unit.conversion_to(unit).map_or(1.0, |f| 1.0 / f);
        let mut re = Vec::with_capacity(frequencies.len());
        let mut im = Vec::with_capacity(frequencies.len());
        for (k, &f) in frequencies.iter().enumerate() {
            let omega = self.unit.angular(f * factor);
            let point = self.point(omega);
            let h = self.evaluator.eval(point).map_err(|_| {
                Problem::invalid_field(
                    format!("frequencies[{k}]"),
                    "the model is singular at this frequency",
                )
            })?;
            re.push(complex_json(&h, |z| z.re));
            im.push(complex_json(&h, |z| z.im));
        }
        Ok(json!({
            "mach": self.mach,
            "frequency_unit": unit.as_str(),
            "frequencies": frequencies,
            "re": re,
            "im": im,
        }))
    }

    /// s = iω, or z = e^{iωh} for a discrete-time model.
    fn point(&self, omega: f64) -> c64 {
        match (self.discrete(), self.sampling_time) {
            (true, Some(h)) => c64::new((omega * h).cos(), (omega * h).sin()),
            _ => c64::new(0.0, omega),
        }
    }

    fn evaluation_request(&self, request: &Value) -> Result<(Vec<f64>, FrequencyUnit), Problem> {
        let mut errors = Errors::default();
        let Some(body) = request.as_object() else {
            return Err(Problem::invalid_field(
                "",
                "the request must be a JSON object",
            ));
        };
        for key in body
            .keys()
            .filter(|k| !["mach", "frequencies", "frequency_unit"].contains(&k.as_str()))
        {
            errors.push(key.clone(), "unknown field");
        }
        let unit = match body.get("frequency_unit") {
            None | Some(Value::Null) => self.unit,
            Some(v) => match v.as_str().and_then(FrequencyUnit::parse) {
                Some(u) if self.unit.conversion_to(u).is_some() => u,
                Some(u) => {
                    errors.push(
                        "frequency_unit",
                        format!(
                            "cannot convert between the model's \"{}\" and \"{}\"",
                            self.unit.as_str(),
                            u.as_str()
                        ),
                    );
                    self.unit
                }
                None => {
                    errors.push("frequency_unit", "must be \"hz\", \"rad/s\" or \"reduced\"");
                    self.unit
                }
            },
        };
        let mut frequencies = Vec::new();
        match body.get("frequencies").and_then(Value::as_array) {
            None => errors.push("frequencies", "is required: an array of numbers"),
            Some(list) => {
                for (k, x) in list.iter().enumerate() {
                    match finite_number(x) {
                        Ok(f) => frequencies.push(f),
                        Err(message) => errors.push(format!("frequencies[{k}]"), message),
                    }
                }
            }
        }
        errors.into_result("the evaluation request")?;
        Ok((frequencies, unit))
    }
}

fn complex_json(h: &Mat<c64>, part: impl Fn(c64) -> f64) -> Value {
    Value::Array(
        (0..h.nrows())
            .map(|i| Value::Array((0..h.ncols()).map(|j| number(part(h[(i, j)]))).collect()))
            .collect(),
    )
}

const IMPORT_FIELDS: [&str; 13] = [
    "name",
    "time",
    "sampling_time",
    "frequency_unit",
    "inputs",
    "outputs",
    "E",
    "A",
    "B",
    "C",
    "D",
    "D1",
    "D2",
];

fn import_model(v: &Value) -> Result<StoredModel, Problem> {
    let Some(body) = v.as_object() else {
        return Err(Problem::invalid_field(
            "",
            "the model must be a JSON object",
        ));
    };
    let mut errors = Errors::default();
    for key in body.keys().filter(|k| !IMPORT_FIELDS.contains(&k.as_str())) {
        errors.push(key.clone(), "unknown field");
    }
    let name = match body.get("name") {
        Some(Value::String(s)) if !s.trim().is_empty() => s.clone(),
        _ => {
            errors.push("name", "is required: a non-empty string");
            String::new()
        }
    };
    let time = match body.get("time").map(|t| t.as_str()) {
        None | Some(Some("continuous")) => "continuous",
        Some(Some("discrete")) => "discrete",
        _ => {
            errors.push("time", "must be \"continuous\" or \"discrete\"");
            "continuous"
        }
    };
    let sampling_time = match body.get("sampling_time") {
        None | Some(Value::Null) => None,
        Some(v) => match finite_number(v) {
            Ok(h) if h > 0.0 => Some(h),
            _ => {
                errors.push("sampling_time", "must be a positive number");
                None
            }
        },
    };
    if time == "discrete" && sampling_time.is_none() {
        errors.push("sampling_time", "is required for a discrete-time model");
    }
    let unit = match body.get("frequency_unit") {
        None | Some(Value::Null) => FrequencyUnit::RadPerS,
        Some(v) => v
            .as_str()
            .and_then(FrequencyUnit::parse)
            .unwrap_or_else(|| {
                errors.push("frequency_unit", "must be \"hz\", \"rad/s\" or \"reduced\"");
                FrequencyUnit::RadPerS
            }),
    };
    let ss = import_matrices(body, &mut errors);
    let inputs = import_names(
        body,
        "inputs",
        ss.as_ref().map(StateSpace::n_inputs),
        &mut errors,
    );
    let outputs = import_names(
        body,
        "outputs",
        ss.as_ref().map(StateSpace::n_outputs),
        &mut errors,
    );
    errors.into_result("the model")?;
    let ss = ss.ok_or_else(|| Problem::invalid_field("A", "the matrices are incomplete"))?;
    let form = if ss.e.is_some() { "descriptor" } else { "ode" };
    let set = MatrixSet::from_state_space(&ss);
    let realizations = if ss.e.is_some() {
        Realizations::StateSpace {
            ode: None,
            descriptor: Some(set),
        }
    } else {
        Realizations::StateSpace {
            ode: Some(set),
            descriptor: None,
        }
    };
    Ok(StoredModel {
        name,
        time: time.to_string(),
        sampling_time,
        frequency_unit: unit.as_str().to_string(),
        inputs,
        outputs,
        form: form.to_string(),
        quality: None,
        realizations,
    })
}

fn import_matrices(
    body: &serde_json::Map<String, Value>,
    errors: &mut Errors,
) -> Option<StateSpace> {
    let required = |key: &str, errors: &mut Errors| {
        let v = body.get(key);
        if v.is_none_or(Value::is_null) {
            errors.push(key, "is required");
        }
        v.filter(|v| !v.is_null())
    };
    let a = required("A", errors).and_then(|v| read_matrix(v, "A", None, None, errors))?;
    let n = a.nrows();
    if a.ncols() != n && n > 0 {
        errors.push("A", "must be square");
        return None;
    }
    let b = required("B", errors).and_then(|v| read_matrix(v, "B", Some(n), None, errors));
    let c = required("C", errors).and_then(|v| read_matrix(v, "C", None, Some(n), errors));
    let (b, c) = (b?, c?);
    let (p, m) = (c.nrows(), b.ncols());
    let d = match body.get("D").filter(|v| !v.is_null()) {
        Some(v) => read_matrix(v, "D", Some(p), Some(m), errors)?,
        None => Mat::zeros(p, m),
    };
    let optional =
        |key: &str, rows, cols, errors: &mut Errors| match body.get(key).filter(|v| !v.is_null()) {
            Some(v) => read_matrix(v, key, Some(rows), Some(cols), errors).map(Some),
            None => Some(None),
        };
    let e = optional("E", n, n, errors)?;
    let d1 = optional("D1", p, m, errors)?;
    let d2 = optional("D2", p, m, errors)?;
    Some(StateSpace {
        e,
        a,
        b,
        c,
        d,
        d1,
        d2,
    })
}

fn import_names(
    body: &serde_json::Map<String, Value>,
    key: &str,
    expected: Option<usize>,
    errors: &mut Errors,
) -> Option<Vec<String>> {
    let v = body.get(key).filter(|v| !v.is_null())?;
    let names: Option<Vec<String>> = v
        .as_array()
        .and_then(|l| l.iter().map(|n| n.as_str().map(str::to_string)).collect());
    match (names, expected) {
        (None, _) => {
            errors.push(key, "must be an array of strings");
            None
        }
        (Some(n), Some(e)) if n.len() != e => {
            errors.push(key, format!("has {} names but the model has {e}", n.len()));
            None
        }
        (Some(n), _) => Some(n),
    }
}

/// A parametric model as stored: everything its instances need, nothing they recompute.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ParametricSet {
    pub method: String,
    /// resolved options, as recorded on the job
    pub options: Value,
    pub mach: Vec<f64>,
    pub weights: Vec<f64>,
    pub omegas: Vec<f64>,
    pub scale: f64,
    pub n_outputs: usize,
    pub n_inputs: usize,
    /// training data per Mach, [k][i][j] flattened
    pub samples_re: Vec<Vec<f64>>,
    pub samples_im: Vec<Vec<f64>>,
    /// projected local realizations (global basis), in s/scale
    pub local: Vec<MatrixSet>,
    pub singular_values: Vec<f64>,
    /// the order of the built form at the middle training Mach
    pub order: usize,
    /// poles kept at every Mach (global basis)
    #[serde(default)]
    pub pole_count: Option<usize>,
    /// the engine model, rebuilt once from the fields above
    #[serde(skip)]
    engine: std::sync::OnceLock<std::sync::Arc<ParametricModel>>,
}

impl ParametricSet {
    fn from_engine(model: &ParametricModel, options: &RealizeOptions) -> Self {
        let flatten = |part: fn(&c64) -> f64| -> Vec<Vec<f64>> {
            model
                .samples
                .iter()
                .map(|values| {
                    values
                        .iter()
                        .flat_map(|m| {
                            (0..m.nrows())
                                .flat_map(move |i| (0..m.ncols()).map(move |j| part(&m[(i, j)])))
                        })
                        .collect()
                })
                .collect()
        };
        let local = model
            .local
            .iter()
            .map(|d| {
                MatrixSet::from_state_space(&StateSpace {
                    e: Some(d.e.clone()),
                    a: d.a.clone(),
                    b: d.b.clone(),
                    c: d.c.clone(),
                    d: Mat::zeros(d.c.nrows(), d.b.ncols()),
                    d1: None,
                    d2: None,
                })
            })
            .collect();
        let middle = model.mach[model.mach.len() / 2];
        let order = model
            .instantiate(middle)
            .map(|i| i.state_space(options.engine.form).order())
            .unwrap_or(0);
        ParametricSet {
            method: match model.method {
                Method::GlobalBasis => "global_basis",
                Method::TmInterpolation => "tm_interpolation",
            }
            .to_string(),
            options: resolved_options_json(options),
            mach: model.mach.clone(),
            weights: model.weights.clone(),
            omegas: model.omegas.clone(),
            scale: model.scale,
            n_outputs: model.n_outputs(),
            n_inputs: model.n_inputs(),
            samples_re: flatten(|z| z.re),
            samples_im: flatten(|z| z.im),
            local,
            singular_values: model.singular_values.clone(),
            order,
            pole_count: model.pole_count,
            engine: std::sync::OnceLock::new(),
        }
    }

    fn engine(&self) -> Result<std::sync::Arc<ParametricModel>, Problem> {
        if let Some(model) = self.engine.get() {
            return Ok(model.clone());
        }
        let model = std::sync::Arc::new(self.to_engine()?);
        Ok(self.engine.get_or_init(|| model).clone())
    }

    fn to_engine(&self) -> Result<ParametricModel, Problem> {
        let corrupt = |what: &str| Problem::new(500, "corrupt model", what.to_string());
        let options =
            parse_realize_options(Some(&self.options)).map_err(|_| corrupt("stored options"))?;
        let (p, m) = (self.n_outputs, self.n_inputs);
        let sizes_ok = self
            .samples_re
            .iter()
            .chain(&self.samples_im)
            .all(|v| v.len() == self.omegas.len() * p * m);
        let counts_ok = self.mach.len() >= 2
            && self.samples_re.len() == self.mach.len()
            && self.samples_im.len() == self.mach.len();
        if !sizes_ok || !counts_ok {
            return Err(corrupt("stored samples have the wrong size"));
        }
        let samples = self
            .samples_re
            .iter()
            .zip(&self.samples_im)
            .map(|(re, im)| {
                (0..self.omegas.len())
                    .map(|k| {
                        Mat::from_fn(p, m, |i, j| {
                            c64::new(re[k * p * m + i * m + j], im[k * p * m + i * m + j])
                        })
                    })
                    .collect()
            })
            .collect();
        let local = self
            .local
            .iter()
            .map(|set| {
                let ss = set.to_state_space()?;
                Ok(Descriptor {
                    e: ss.e.ok_or_else(|| corrupt("local realization without E"))?,
                    a: ss.a,
                    b: ss.b,
                    c: ss.c,
                })
            })
            .collect::<Result<Vec<_>, Problem>>()?;
        Ok(ParametricModel {
            method: if self.method == "global_basis" {
                Method::GlobalBasis
            } else {
                Method::TmInterpolation
            },
            options: options.engine,
            mach: self.mach.clone(),
            weights: self.weights.clone(),
            omegas: self.omegas.clone(),
            scale: self.scale,
            samples,
            local,
            singular_values: self.singular_values.clone(),
            per_mach: Vec::new(),
            pole_count: self.pole_count,
        })
    }

    fn instantiate(&self, mach: f64) -> Result<ParametricInstance, Problem> {
        let model = self.engine()?;
        model.instantiate(mach).map_err(|e| match e {
            numerics::Error::InvalidOption { option, message } => {
                Problem::invalid_field(option, message)
            }
            other => Problem::new(422, other.title(), other.to_string()),
        })
    }
}

fn run_parametric(
    dataset: &Dataset,
    options: &RealizeOptions,
    method: ParametricMethod,
    monitor: &dyn Monitor,
) -> Result<StoredModel, numerics::Error> {
    let method = match method {
        ParametricMethod::GlobalBasis => Method::GlobalBasis,
        ParametricMethod::TmInterpolation => Method::TmInterpolation,
    };
    let model = numerics::parametric::build(&dataset.data, method, &options.engine, monitor)?;
    let worst = |f: fn(&numerics::parametric::TrainingFit) -> f64| {
        model.per_mach.iter().map(f).fold(0.0, f64::max)
    };
    let quality = json!({
        "normalized_error": number(worst(|t| t.normalized_error)),
        "max_abs_error": number(worst(|t| t.max_abs_error)),
        "singular_values": model.singular_values.iter().take(REPORTED_SINGULAR_VALUES).map(|&s| number(s)).collect::<Vec<_>>(),
        "stable": model.per_mach.iter().all(|t| t.stable),
        "per_mach": model.per_mach.iter().map(|t| json!({"mach": t.mach, "normalized_error": number(t.normalized_error)})).collect::<Vec<_>>(),
    });
    let realizations =
        Realizations::Parametric(Box::new(ParametricSet::from_engine(&model, options)));
    Ok(StoredModel::realized(
        dataset,
        options.engine.form,
        quality,
        realizations,
    ))
}
