//! The linear assignment problem (Kuhn 1955; Munkres 1957), in the O(n³) shortest augmenting
//! path form with row and column potentials (Jonker and Volgenant 1987): the permutation σ
//! minimizing Σᵢ cost[i][σ(i)] of a square cost matrix. Written here because the registry's
//! implementation (`pathfinding::kuhn_munkres`) takes `Ord` weights (integers): relative pole
//! distances would have to be quantized, and two close poles could tie where they differ.

/// For each row i the column σ(i) of a minimum-cost assignment. Costs must be finite.
pub fn assign(cost: &[Vec<f64>]) -> Vec<usize> {
    let n = cost.len();
    // 1-based arrays with a sentinel column 0, as the augmenting-path recursion wants them
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; n + 1];
    let mut row_of = vec![0usize; n + 1];
    let mut way = vec![0usize; n + 1];
    for i in 1..=n {
        row_of[0] = i;
        let mut column = 0;
        let mut least = vec![f64::INFINITY; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[column] = true;
            let row = row_of[column];
            let (mut delta, mut next) = (f64::INFINITY, 0);
            for j in 1..=n {
                if used[j] {
                    continue;
                }
                let reduced = cost[row - 1][j - 1] - u[row] - v[j];
                if reduced < least[j] {
                    least[j] = reduced;
                    way[j] = column;
                }
                if least[j] < delta {
                    delta = least[j];
                    next = j;
                }
            }
            for j in 0..=n {
                if used[j] {
                    u[row_of[j]] += delta;
                    v[j] -= delta;
                } else {
                    least[j] -= delta;
                }
            }
            column = next;
            if row_of[column] == 0 {
                break;
            }
        }
        while column != 0 {
            let previous = way[column];
            row_of[column] = row_of[previous];
            column = previous;
        }
    }
    let mut sigma = vec![0; n];
    for j in 1..=n {
        if row_of[j] > 0 {
            sigma[row_of[j] - 1] = j - 1;
        }
    }
    sigma
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every permutation of a 6 × 6 matrix tried: the assignment's cost is the least.
    #[test]
    fn the_assignment_is_the_cheapest_permutation() {
        let n = 6;
        let cost: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| ((i * 7 + j * 13) % 11) as f64 + 0.1 * (i as f64 - j as f64).abs())
                    .collect()
            })
            .collect();
        let total = |s: &[usize]| s.iter().enumerate().map(|(i, &j)| cost[i][j]).sum::<f64>();
        let sigma = assign(&cost);
        let mut sorted = sigma.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..n).collect::<Vec<_>>());
        let mut best = f64::INFINITY;
        let mut p: Vec<usize> = (0..n).collect();
        permutations(&mut p, 0, &mut |s| best = best.min(total(s)));
        assert!(
            (total(&sigma) - best).abs() < 1e-12,
            "{} vs {best}",
            total(&sigma)
        );
    }

    fn permutations(p: &mut Vec<usize>, k: usize, visit: &mut dyn FnMut(&[usize])) {
        if k == p.len() {
            visit(p);
            return;
        }
        for i in k..p.len() {
            p.swap(k, i);
            permutations(p, k + 1, visit);
            p.swap(k, i);
        }
    }
}
