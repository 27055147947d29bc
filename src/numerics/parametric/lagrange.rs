//! Barycentric Lagrange interpolation (Berrut and Trefethen 2004), the interpolation in Mach of
//! paper 000 eq. (10): weights summed in logarithms so that many close nodes do not underflow.

/// w_j = 1 / Π_{k≠j}(x_j − x_k), scaled to a largest magnitude of 1 (the scale cancels in
/// the formula). Products of many small differences underflow, so the logarithm is summed.
pub fn barycentric_weights(nodes: &[f64]) -> Vec<f64> {
    let signed_logs: Vec<(f64, f64)> = nodes
        .iter()
        .enumerate()
        .map(|(j, &xj)| {
            nodes.iter().enumerate().filter(|(k, _)| *k != j).fold(
                (1.0, 0.0),
                |(sign, log), (_, &xk)| {
                    let d = xj - xk;
                    (sign * d.signum(), log - d.abs().ln())
                },
            )
        })
        .collect();
    let top = signed_logs
        .iter()
        .map(|(_, log)| *log)
        .fold(f64::NEG_INFINITY, f64::max);
    signed_logs
        .iter()
        .map(|(sign, log)| sign * (log - top).exp())
        .collect()
}

/// φ_l(x) of the barycentric Lagrange formula (second form); exact at the nodes.
pub fn lagrange_coefficients(nodes: &[f64], weights: &[f64], x: f64) -> Vec<f64> {
    if let Some(j) = nodes.iter().position(|&n| n == x) {
        return (0..nodes.len()).map(|k| (k == j) as u8 as f64).collect();
    }
    let terms: Vec<f64> = nodes
        .iter()
        .zip(weights)
        .map(|(&n, &w)| w / (x - n))
        .collect();
    let total: f64 = terms.iter().sum();
    terms.iter().map(|t| t / total).collect()
}
