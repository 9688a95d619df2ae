//! T0 identified by ARX of the right order from nominal closed-loop data reproduces the
//! exact T0 to 1e-8 (data and exact T0 from tests/data/gen_closed_loop_t0.py: a 1-DOF PI
//! loop around a second-order plant, simulated sample by sample).

use nomsens_ident::{ArxOrders, IdData, arx};
use serde::Deserialize;

#[derive(Deserialize)]
struct ClosedLoop {
    sample_time: f64,
    na: usize,
    nb: usize,
    nk: usize,
    r: Vec<f64>,
    y: Vec<f64>,
    t0_num: Vec<f64>,
    t0_den: Vec<f64>,
}

#[test]
#[allow(clippy::print_stderr)]
fn arx_of_the_right_order_reproduces_t0() {
    let data: ClosedLoop = serde_json::from_str(include_str!("data/closed_loop_t0.json")).unwrap();
    let id = IdData::new(&data.r, &data.y, data.sample_time).unwrap();
    let fit = arx(
        &id,
        ArxOrders {
            na: data.na,
            nb: data.nb,
            nk: data.nk,
        },
    )
    .unwrap();
    let model = fit.model();
    assert_eq!(model.delay(), data.nk);
    assert_eq!(model.sample_time(), data.sample_time);
    for (found, exact) in model.num().iter().zip(&data.t0_num) {
        assert!((found - exact).abs() < 1e-8, "num {found} vs {exact}");
    }
    assert_eq!(model.den().len(), data.t0_den.len());
    for (found, exact) in model.den().iter().zip(&data.t0_den) {
        assert!((found - exact).abs() < 1e-8, "den {found} vs {exact}");
    }
    // The identified T0 simulates the loop's output from r.
    let y_model = model.filter(&data.r);
    let worst = y_model
        .iter()
        .zip(&data.y)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let coefficient_error = model
        .num()
        .iter()
        .zip(&data.t0_num)
        .chain(model.den().iter().zip(&data.t0_den))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    eprintln!("T0 coefficient error {coefficient_error:.2e}, simulated output error {worst:.2e}");
    assert!(worst < 1e-8, "simulated T0 deviates by {worst}");
}
