//! Time responses (first-order hold for continuous models, the recursion for discrete ones)
//! against closed-form solutions and an independent fine Runge–Kutta integration.

// index loops read like the textbook elimination and recursion they check
#![allow(clippy::needless_range_loop)]

use faer::Mat;

use aerorom::numerics::models::simulate::simulate;
use aerorom::numerics::models::state_space::TimeDomain;
use aerorom::numerics::{Error, StateSpace};

fn model(a: Vec<Vec<f64>>, b: Vec<Vec<f64>>, c: Vec<Vec<f64>>, d: Vec<Vec<f64>>) -> StateSpace {
    let m = |v: &Vec<Vec<f64>>, rows: usize, cols: usize| Mat::from_fn(rows, cols, |i, j| v[i][j]);
    let (n, n_u, n_y) = (a.len(), b[0].len(), c.len());
    StateSpace {
        e: None,
        a: m(&a, n, n),
        b: m(&b, n, n_u),
        c: m(&c, n_y, n),
        d: m(&d, n_y, n_u),
        d1: None,
        d2: None,
    }
}

/// ẋ = −x + u, u = t, x(0) = x0: x(t) = t − 1 + (x0 + 1)e^{−t}, exact at every sample.
#[test]
fn ramp_response_of_a_first_order_system_is_exact() {
    let m = model(
        vec![vec![-1.0]],
        vec![vec![1.0]],
        vec![vec![2.0]],
        vec![vec![0.5]],
    );
    let h = 0.173;
    let x0 = 0.7;
    let inputs: Vec<Vec<f64>> = (0..200).map(|k| vec![k as f64 * h]).collect();
    let r = simulate(&m, TimeDomain::Continuous, h, &inputs, Some(&[x0])).expect("response");
    assert_eq!(r.time.len(), 200);
    for (k, (t, y)) in r.time.iter().zip(&r.outputs).enumerate() {
        assert!((t - k as f64 * h).abs() < 1e-12);
        let x = t - 1.0 + (x0 + 1.0) * (-t).exp();
        let exact = 2.0 * x + 0.5 * t;
        assert!(
            (y[0] - exact).abs() < 1e-12 * (1.0 + exact.abs()),
            "{t}: {} vs {exact}",
            y[0]
        );
    }
}

/// y = D1·u̇ for a ramp u = 3t: the slope is exact for a piecewise-linear input.
#[test]
fn a_first_degree_polynomial_part_sees_the_input_slope() {
    let mut m = model(
        vec![vec![-2.0]],
        vec![vec![0.0]],
        vec![vec![0.0]],
        vec![vec![1.0]],
    );
    m.d1 = Some(Mat::from_fn(1, 1, |_, _| 0.25));
    let h = 0.1;
    let inputs: Vec<Vec<f64>> = (0..10).map(|k| vec![3.0 * k as f64 * h]).collect();
    let r = simulate(&m, TimeDomain::Continuous, h, &inputs, None).expect("response");
    for (t, y) in r.time.iter().zip(&r.outputs) {
        assert!((y[0] - (3.0 * t + 0.75)).abs() < 1e-12, "{t}: {}", y[0]);
    }
}

/// A lightly damped two-input, two-output system of order 4 driven by a piecewise-linear
/// input, against classical RK4 with 400 substeps per sample on the same interpolated input.
#[test]
fn mimo_response_matches_a_fine_runge_kutta_integration() {
    let a = vec![
        vec![0.0, 1.0, 0.0, 0.0],
        vec![-25.0, -0.5, 3.0, 0.0],
        vec![0.0, 0.0, 0.0, 1.0],
        vec![2.0, 0.0, -81.0, -0.9],
    ];
    let b = vec![
        vec![0.0, 0.0],
        vec![1.0, 0.5],
        vec![0.0, 0.0],
        vec![-0.3, 2.0],
    ];
    let c = vec![vec![1.0, 0.0, 0.5, 0.0], vec![0.0, 0.2, 0.0, 1.0]];
    let d = vec![vec![0.1, 0.0], vec![0.0, -0.2]];
    let m = model(a.clone(), b.clone(), c.clone(), d.clone());
    let h = 0.05;
    let steps = 120;
    let inputs: Vec<Vec<f64>> = (0..steps)
        .map(|k| {
            let t = k as f64 * h;
            vec![
                (3.0 * t).sin() + if k % 17 == 0 { 1.0 } else { 0.0 },
                t.min(2.0),
            ]
        })
        .collect();
    let x0 = [0.1, -0.2, 0.05, 0.0];
    let r = simulate(&m, TimeDomain::Continuous, h, &inputs, Some(&x0)).expect("response");

    let f = |x: &[f64; 4], u: &[f64]| -> [f64; 4] {
        let mut dx = [0.0; 4];
        for i in 0..4 {
            dx[i] = (0..4).map(|j| a[i][j] * x[j]).sum::<f64>()
                + (0..2).map(|j| b[i][j] * u[j]).sum::<f64>();
        }
        dx
    };
    let input_at = |k: usize, theta: f64| -> Vec<f64> {
        (0..2)
            .map(|j| inputs[k][j] + theta * (inputs[k + 1][j] - inputs[k][j]))
            .collect()
    };
    let mut x = x0;
    let sub = 400;
    let dt = h / sub as f64;
    let mut worst: f64 = 0.0;
    for k in 0..steps {
        for i in 0..2 {
            let y: f64 = (0..4).map(|j| c[i][j] * x[j]).sum::<f64>()
                + (0..2).map(|j| d[i][j] * inputs[k][j]).sum::<f64>();
            worst = worst.max((y - r.outputs[k][i]).abs());
        }
        if k + 1 == steps {
            break;
        }
        for s in 0..sub {
            let th = |frac: f64| (s as f64 + frac) / sub as f64;
            let add = |x: &[f64; 4], dx: &[f64; 4], w: f64| -> [f64; 4] {
                std::array::from_fn(|i| x[i] + w * dx[i])
            };
            let k1 = f(&x, &input_at(k, th(0.0)));
            let k2 = f(&add(&x, &k1, 0.5 * dt), &input_at(k, th(0.5)));
            let k3 = f(&add(&x, &k2, 0.5 * dt), &input_at(k, th(0.5)));
            let k4 = f(&add(&x, &k3, dt), &input_at(k, th(1.0)));
            x = std::array::from_fn(|i| {
                x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
    }
    assert!(worst < 1e-9, "largest difference from RK4: {worst}");
}

/// A discrete model is its recursion x_{k+1} = A x_k + B u_k, y_k = C x_k + D u_k.
#[test]
fn discrete_models_follow_their_recursion() {
    let m = model(
        vec![vec![0.5, 0.1], vec![-0.2, 0.9]],
        vec![vec![1.0], vec![0.5]],
        vec![vec![1.0, -1.0]],
        vec![vec![0.3]],
    );
    let h = 0.02;
    let inputs: Vec<Vec<f64>> = (0..30).map(|k| vec![((k * 7) % 5) as f64 - 2.0]).collect();
    let r = simulate(
        &m,
        TimeDomain::Discrete { sampling_time: h },
        h,
        &inputs,
        Some(&[1.0, 0.0]),
    )
    .expect("response");
    let mut x = [1.0, 0.0];
    for k in 0..30 {
        let u = inputs[k][0];
        let y = x[0] - x[1] + 0.3 * u;
        assert!((r.outputs[k][0] - y).abs() < 1e-12, "{k}");
        x = [
            0.5 * x[0] + 0.1 * x[1] + u,
            -0.2 * x[0] + 0.9 * x[1] + 0.5 * u,
        ];
    }
}

fn field(e: Error) -> String {
    match e {
        Error::InvalidOption { option, .. } => option,
        other => panic!("expected an option error, got {other:?}"),
    }
}

#[test]
fn bad_requests_name_the_field() {
    let m = model(
        vec![vec![-1.0]],
        vec![vec![1.0]],
        vec![vec![1.0]],
        vec![vec![0.0]],
    );
    let inputs = vec![vec![1.0]; 5];
    let run =
        |m: &StateSpace, time: TimeDomain, h: f64, inputs: &[Vec<f64>], x0: Option<&[f64]>| {
            field(simulate(m, time, h, inputs, x0).expect_err("refused"))
        };
    let c = TimeDomain::Continuous;
    assert_eq!(run(&m, c, 0.0, &inputs, None), "time_step");
    assert_eq!(run(&m, c, -1.0, &inputs, None), "time_step");
    assert_eq!(run(&m, c, f64::NAN, &inputs, None), "time_step");
    let ragged = vec![vec![1.0], vec![1.0, 2.0]];
    assert_eq!(run(&m, c, 0.1, &ragged, None), "inputs[1]");
    assert_eq!(run(&m, c, 0.1, &inputs, Some(&[0.0, 1.0])), "initial_state");
    let discrete = TimeDomain::Discrete { sampling_time: 0.1 };
    assert_eq!(run(&m, discrete, 0.2, &inputs, None), "time_step");
    let mut with_d2 = m.clone();
    with_d2.d2 = Some(Mat::from_fn(1, 1, |_, _| 1.0));
    assert_eq!(run(&with_d2, c, 0.1, &inputs, None), "model_id");
    // no inputs at all: an empty response, not a panic
    let r = simulate(&m, c, 0.1, &[], None).expect("empty");
    assert!(r.time.is_empty() && r.outputs.is_empty());
}
