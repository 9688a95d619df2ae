//! With white output noise ARX is biased and OE is not: a second-order system, 2000
//! samples, SNR 10 (output-noise variance a tenth of the noise-free output's variance).

mod common;

use common::{simulate, white_noise};
use nomsens_ident::{ArxOrders, IdData, OeOptions, OeOrders, arx, oe};

fn parameter_error(num: &[f64], den: &[f64], true_num: &[f64], true_den: &[f64]) -> f64 {
    num.iter()
        .zip(true_num)
        .chain(den[1..].iter().zip(&true_den[1..]))
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
#[allow(clippy::print_stderr)]
fn oe_is_unbiased_where_arx_is_biased() {
    // Poles 0.9 ± 0.2i (modulus 0.92): slow enough that equation-error bias is large.
    let true_num = [0.5, 0.3];
    let true_den = [1.0, -1.8, 0.85];
    let n = 2000;
    let mut arx_errors = Vec::new();
    let mut oe_errors = Vec::new();
    for seed in 0..5u64 {
        let u = white_noise(100 + seed, n, 1.0);
        let clean = simulate(&true_num, &true_den, 1, &u);
        let mean = clean.iter().sum::<f64>() / n as f64;
        let var = clean.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        let noise = white_noise(200 + seed, n, (var / 10.0).sqrt());
        let y: Vec<f64> = clean.iter().zip(&noise).map(|(a, b)| a + b).collect();
        let data = IdData::new(&u, &y, 1.0).unwrap();
        let arx_fit = arx(
            &data,
            ArxOrders {
                na: 2,
                nb: 2,
                nk: 1,
            },
        )
        .unwrap();
        let oe_fit = oe(
            &data,
            OeOrders {
                nb: 2,
                nf: 2,
                nk: 1,
            },
            &OeOptions::default(),
        )
        .unwrap();
        assert!(oe_fit.diagnostics().converged, "{:?}", oe_fit.diagnostics());
        arx_errors.push(parameter_error(
            arx_fit.model().num(),
            arx_fit.model().den(),
            &true_num,
            &true_den,
        ));
        oe_errors.push(parameter_error(
            oe_fit.model().num(),
            oe_fit.model().den(),
            &true_num,
            &true_den,
        ));
    }
    // In every realisation OE's error is well below ARX's, and on average by a factor > 3.
    for (a, o) in arx_errors.iter().zip(&oe_errors) {
        assert!(o < a, "OE {o} vs ARX {a}");
    }
    let mean_arx = arx_errors.iter().sum::<f64>() / 5.0;
    let mean_oe = oe_errors.iter().sum::<f64>() / 5.0;
    assert!(
        mean_oe * 3.0 < mean_arx,
        "mean OE error {mean_oe} vs ARX {mean_arx}"
    );
    eprintln!("parameter errors ARX {arx_errors:.4?} OE {oe_errors:.4?}");
    // OE's error is at the statistical level of 2000 samples at SNR 10: a few percent.
    assert!(mean_oe < 0.05, "mean OE error {mean_oe}");
}
