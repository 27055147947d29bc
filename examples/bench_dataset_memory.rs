//! Peak memory of reading a large `POST /v1/datasets` body two ways (issue 23, item 1): the
//! streaming seed the service uses, and serde's derived reading of the documented type.
//!
//!     cargo run --release --features bench --example bench_dataset_memory -- seed|derive [N_FREQ N_Y N_U]
//!
//! One reader per process (the kernel's high-water mark, VmHWM, only grows). The body is a
//! single-response dataset of N_FREQ frequencies (default 400 000) of N_Y × N_U (default
//! 1 × 8) numbers written with 17 significant digits, as a solver's export is; the figure
//! printed is the high-water mark's growth while reading, against the body's size.

use std::fmt::Write;
use std::time::Instant;

use aerorom::contract::dataset::{parse_dataset, DatasetInput, DatasetLimits};
use aerorom::numerics::linalg::rng::Rng;

fn high_water_mark_bytes() -> usize {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<usize>().ok())
        .map_or(0, |kb| kb * 1024)
}

fn array(out: &mut String, rng: &mut Rng, n_f: usize, n_y: usize, n_u: usize) {
    out.push('[');
    for k in 0..n_f {
        out.push_str(if k == 0 { "[" } else { ",[" });
        for i in 0..n_y {
            out.push_str(if i == 0 { "[" } else { ",[" });
            for j in 0..n_u {
                let sep = if j == 0 { "" } else { "," };
                let _ = write!(out, "{sep}{:.16e}", rng.normal());
            }
            out.push(']');
        }
        out.push(']');
    }
    out.push(']');
}

fn body(n_f: usize, n_y: usize, n_u: usize) -> String {
    let mut rng = Rng::new(23);
    let mut out = String::from(r#"{"name":"memory","frequency_unit":"hz","frequencies":["#);
    for k in 0..n_f {
        let sep = if k == 0 { "" } else { "," };
        let _ = write!(out, "{sep}{}", (k + 1) as f64 * 0.01);
    }
    out.push_str(r#"],"samples":[{"re":"#);
    array(&mut out, &mut rng, n_f, n_y, n_u);
    out.push_str(r#","im":"#);
    array(&mut out, &mut rng, n_f, n_y, n_u);
    out.push_str("}]}");
    out
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mode = args.first().map_or("seed", String::as_str).to_string();
    let size = |k: usize, default: usize| {
        args.get(k)
            .and_then(|a| a.parse::<usize>().ok())
            .unwrap_or(default)
    };
    let (n_f, n_y, n_u) = (size(1, 400_000), size(2, 1), size(3, 8));
    let text = body(n_f, n_y, n_u);
    let before = high_water_mark_bytes();
    let start = Instant::now();
    let read = match mode.as_str() {
        "derive" => serde_json::from_slice::<DatasetInput>(text.as_bytes())
            .map(|_| ())
            .map_err(|e| e.to_string()),
        _ => parse_dataset(text.as_bytes(), DatasetLimits::default())
            .map(|_| ())
            .map_err(|p| p.detail),
    };
    let seconds = start.elapsed().as_secs_f64();
    let grown = high_water_mark_bytes().saturating_sub(before);
    let mib = |b: usize| b as f64 / (1024.0 * 1024.0);
    println!(
        "{mode:<6} {n_f} × {n_y} × {n_u}: body {:.1} MiB, read in {seconds:.2} s, peak grew by \
         {:.1} MiB ({:.2} × the body){}",
        mib(text.len()),
        mib(grown),
        grown as f64 / text.len() as f64,
        read.err()
            .map(|e| format!(", refused: {e}"))
            .unwrap_or_default()
    );
}
