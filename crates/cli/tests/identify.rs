//! `source = "identify"` with explicit ARX orders and with FIR (explicit and automatic
//! length): on the noise-free nominal simulation each gives nearly the exact Ivar.

mod common;

use common::*;

fn ivar_with(name: &str, identify_table: &str) -> (f64, String) {
    let directory = m2f_copy(name);
    let config = directory.join("m2f-identify.toml");
    edit(
        &config,
        "structure = \"arx\"                  # orders omitted: selected automatically by BIC\nmax_order = 4",
        identify_table,
    );
    let run = nomsens_in(&directory, &["assess", "m2f-identify.toml", "--out", "out"]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(directory.join("out/report.json")).unwrap())
            .unwrap();
    (
        json["cvs"][0]["ivar"].as_f64().unwrap(),
        json["nominal"]["description"].as_str().unwrap().to_string(),
    )
}

fn exact_ivar(name: &str) -> f64 {
    let directory = m2f_copy(name);
    let run = nomsens_in(&directory, &["assess", "m2f.toml", "--out", "out"]);
    assert!(run.status.success(), "stderr: {}", stderr(&run));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(directory.join("out/report.json")).unwrap())
            .unwrap();
    json["cvs"][0]["ivar"].as_f64().unwrap()
}

#[test]
fn explicit_arx_orders_are_used() {
    let (ivar, source) = ivar_with(
        "identify-arx",
        "structure = \"arx\"\nna = 4\nnb = 4\nnk = 1",
    );
    assert!(source.contains("na = 4, nb = 4, nk = 1)"), "{source}");
    let exact = exact_ivar("identify-arx-exact");
    // ARX(4, 4, 1) on noise-free data of a loop whose T0 it nearly contains: 1e-6 relative.
    assert!((ivar - exact).abs() < 1e-6 * exact, "{ivar} vs {exact}");
}

#[test]
fn fir_of_explicit_length_approximates_t0() {
    let (ivar, source) = ivar_with("identify-fir", "structure = \"fir\"\nlength = 120\nnk = 1");
    assert!(
        source.contains("FIR r → y (length = 120, nk = 1)"),
        "{source}"
    );
    let exact = exact_ivar("identify-fir-exact");
    // T0's impulse response decays as 0.80^k (S0's largest pole modulus), so 120 taps
    // leave about 0.80^120 ≈ 2e-12 of it out; least squares on step data adds more.
    // 1e-4 relative is a loose bound that still fails if the taps were misaligned.
    assert!((ivar - exact).abs() < 1e-4 * exact, "{ivar} vs {exact}");
}

#[test]
fn fir_length_is_selected_automatically() {
    let (ivar, source) = ivar_with("identify-fir-auto", "structure = \"fir\"");
    assert!(source.contains("selected automatically"), "{source}");
    let exact = exact_ivar("identify-fir-auto-exact");
    assert!((ivar - exact).abs() < 1e-3 * exact, "{ivar} vs {exact}");
}
