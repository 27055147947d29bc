//! MSC NASTRAN's own OUTPUT4 layout of QHH (issue 23 item 6): one n × n record per
//! (Mach, k) pair, every record named QHH, in the order of the MKAERO1 cards, each card its
//! Mach numbers × its reduced frequencies (Mach-major). The files are written here, by a writer
//! of the formatted OP4 layout of this test's own (1P,3E23.16: 17 significant digits, which
//! round-trip every f64), so the stored values are checked to the last bit; the HTTP import
//! and `realize --op4 --mkaero` read them into the right (Mach, k) samples.

use std::fmt::Write as _;
use std::process::Command;

use serde_json::{json, Value};

use crate::support::server::{assert_problem, Server};

const OP4: &str = "application/x-nastran-op4";
const N_H: usize = 3;

/// Two cards over the same two Mach numbers; the second lists its k out of order, so that the
/// records of one Mach number are not contiguous and not sorted in the file.
fn cards() -> Value {
    json!([
        {"mach": [0.5, 0.8], "k": [0.1, 0.3]},
        {"mach": [0.5, 0.8], "k": [0.6, 0.05]}
    ])
}

/// The records in file order: (Mach, k) of each, as MKAERO1 cards expand.
fn file_order(cards: &Value) -> Vec<(f64, f64)> {
    let mut pairs = Vec::new();
    for card in cards.as_array().unwrap() {
        for m in card["mach"].as_array().unwrap() {
            for k in card["k"].as_array().unwrap() {
                pairs.push((m.as_f64().unwrap(), k.as_f64().unwrap()));
            }
        }
    }
    pairs
}

/// Entry (i, j) of Q at (Mach, k): values with full 53-bit mantissas and a spread of
/// magnitudes, so that a lost digit or a swapped block shows.
fn entry(mach: f64, k: f64, i: usize, j: usize) -> (f64, f64) {
    let seed = (mach * 1e3) as u64 * 1_000_003 + (k * 1e4) as u64 * 7919 + (i * N_H + j) as u64;
    let mix = |x: u64| {
        let x = x.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (x >> 29);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let scale = 10f64.powi(i as i32 - j as i32);
    (
        (mix(seed) - 0.5) * scale * (1.0 + mach),
        (mix(seed + 977) - 0.5) * scale * k,
    )
}

/// Fortran's E23.16 of x: sign, one digit, 16 decimals, a signed two-digit exponent.
fn e23_16(x: f64) -> String {
    let text = format!("{x:.16E}");
    let (mantissa, exponent) = text.split_once('E').unwrap();
    let exponent: i32 = exponent.parse().unwrap();
    let sign = if exponent < 0 { '-' } else { '+' };
    format!("{mantissa:>19}E{sign}{:02}", exponent.abs())
}

/// One complex double-precision square record, dense, 3 numbers a line.
fn record(name: &str, mach: f64, k: f64) -> String {
    let mut text = format!(
        "{:>8}{:>8}{:>8}{:>8}{:<8}1P,3E23.16\n",
        N_H, N_H, 1, 4, name
    );
    for j in 0..N_H {
        writeln!(text, "{:>8}{:>8}{:>8}", j + 1, 1, 2 * N_H).unwrap();
        let numbers: Vec<f64> = (0..N_H)
            .flat_map(|i| {
                let (re, im) = entry(mach, k, i, j);
                [re, im]
            })
            .collect();
        for line in numbers.chunks(3) {
            text.push_str(&line.iter().map(|&x| e23_16(x)).collect::<String>());
            text.push('\n');
        }
    }
    writeln!(text, "{:>8}{:>8}{:>8}", N_H + 1, 1, 1).unwrap();
    text.push_str(&format!("{}\n", e23_16(1.0)));
    text
}

/// A SOL 145-like file: a real matrix before, the QHH records, another matrix after.
fn nastran_file(cards: &Value) -> String {
    let mut text = String::new();
    text.push_str(&format!(
        "{:>8}{:>8}{:>8}{:>8}{:<8}1P,3E23.16\n",
        1, 1, 1, 2, "KHH"
    ));
    text.push_str(&format!("{:>8}{:>8}{:>8}\n{}\n", 1, 1, 1, e23_16(4.0)));
    text.push_str(&format!("{:>8}{:>8}{:>8}\n{}\n", 2, 1, 1, e23_16(1.0)));
    for (mach, k) in file_order(cards) {
        text.push_str(&record("QHH", mach, k));
    }
    text
}

fn encoded(text: &str) -> String {
    text.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// The stored dataset: Mach numbers increasing, at each the union of its cards' k,
/// increasing, each sample the record of its (Mach, k), bit for bit.
fn assert_samples(data: &Value) {
    assert_eq!(data["parameter"], "mach", "{data}");
    assert_eq!(data["frequency_unit"], "reduced");
    assert_eq!(data["frequencies"], json!([0.05, 0.1, 0.3, 0.6]));
    let samples = data["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 2);
    for (sample, mach) in samples.iter().zip([0.5, 0.8]) {
        assert_eq!(sample["mach"], json!(mach));
        for (kk, k) in [0.05, 0.1, 0.3, 0.6].into_iter().enumerate() {
            for i in 0..N_H {
                for j in 0..N_H {
                    let (re, im) = entry(mach, k, i, j);
                    let got_re = sample["re"][kk][i][j].as_f64().unwrap();
                    let got_im = sample["im"][kk][i][j].as_f64().unwrap();
                    assert_eq!(
                        got_re.to_bits(),
                        re.to_bits(),
                        "Mach {mach} k {k} ({i},{j}) re"
                    );
                    assert_eq!(
                        got_im.to_bits(),
                        im.to_bits(),
                        "Mach {mach} k {k} ({i},{j}) im"
                    );
                }
            }
        }
    }
}

#[test]
fn the_test_writer_formats_as_fortran_does() {
    assert_eq!(e23_16(-0.7356519878805686), "-7.3565198788056863E-01");
    assert_eq!(e23_16(1.0), " 1.0000000000000000E+00");
    assert_eq!(e23_16(12345.0), " 1.2345000000000000E+04");
}

#[tokio::test]
async fn nastran_records_become_the_right_samples_over_http() {
    let server = Server::start(&[]);
    let file = nastran_file(&cards());
    let query = format!("matrix=QHH&mkaero={}", encoded(&cards().to_string()));
    let r = server
        .post_raw(
            &format!("/v1/datasets?{query}"),
            OP4,
            file.clone().into_bytes(),
        )
        .await;
    assert_eq!(r.status(), 201, "{}", r.text().await.unwrap_or_default());
    let summary: Value = r.json().await.unwrap();
    assert_eq!(summary["mach"], json!([0.5, 0.8]));
    let id = summary["id"].as_str().unwrap();
    assert_samples(&server.get_json(&format!("/v1/datasets/{id}/data")).await);

    // the layouts are not confused: records without cards, cards that miscount, cards with k
    let post = |query: String| {
        let body = file.clone().into_bytes();
        let server = &server;
        async move {
            server
                .post_raw(&format!("/v1/datasets?{query}"), OP4, body)
                .await
        }
    };
    let problem = assert_problem(
        post("matrix=QHH&k=0.1,0.3".into()).await,
        422,
        Some("mkaero"),
    )
    .await;
    assert!(problem.to_string().contains("8 records"), "{problem}");
    let short = json!([{"mach": [0.5, 0.8], "k": [0.1, 0.3]}]).to_string();
    let problem = assert_problem(
        post(format!("matrix=QHH&mkaero={}", encoded(&short))).await,
        422,
        Some("mkaero"),
    )
    .await;
    assert!(
        problem.to_string().contains("4 (Mach, k) pairs"),
        "{problem}"
    );
    let both = format!("matrix=QHH&k=0.1&mkaero={}", encoded(&short));
    assert_problem(post(both).await, 422, Some("mkaero")).await;
    let typo = json!([{"mach": [0.5], "k": [0.1]}, {"mach": [0.8], "kk": [0.1]}]).to_string();
    assert_problem(
        post(format!("matrix=QHH&mkaero={}", encoded(&typo))).await,
        422,
        Some("mkaero[1]"),
    )
    .await;
    let uneven =
        json!([{"mach": [0.5, 0.8], "k": [0.1, 0.3]}, {"mach": [0.5], "k": [0.6, 0.05, 0.9, 1.2]}])
            .to_string();
    let problem = assert_problem(
        post(format!("matrix=QHH&mkaero={}", encoded(&uneven))).await,
        422,
        Some("mkaero"),
    )
    .await;
    assert!(
        problem.to_string().contains("same reduced frequencies"),
        "{problem}"
    );
}

#[test]
fn realize_reads_nastran_records_with_mkaero() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sol145.op4");
    std::fs::write(&path, nastran_file(&cards())).unwrap();
    let run = |extra: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_aerorom"))
            .args([
                "realize",
                "--op4",
                path.to_str().unwrap(),
                "--matrix",
                "QHH",
            ])
            .args(extra)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let cards = cards().to_string();
    let (code, stdout, stderr) = run(&[
        "--mkaero",
        &cards,
        "--mach",
        "0.5,0.8",
        "--options",
        r#"{"parametric": {"method": "tm_interpolation"}, "order": 4}"#,
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let models: Value = serde_json::from_str(&stdout).unwrap();
    let models = models.as_array().unwrap();
    assert_eq!(models.len(), 2);
    for model in models {
        assert_eq!(model["B"][0].as_array().unwrap().len(), N_H, "{model}");
        assert_eq!(model["C"].as_array().unwrap().len(), N_H, "{model}");
    }
    // cards that miscount name the option
    let (code, _, stderr) = run(&[
        "--mkaero",
        r#"[{"mach": [0.5], "k": [0.1]}]"#,
        "--mach",
        "0.5",
    ]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("--mkaero"), "{stderr}");
}
