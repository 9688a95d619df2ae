//! Writes the historian-style example (`examples/historian/fic101.csv` at the workspace
//! root): a flow loop FIC101 exported the way a plant historian does it.
//!
//! ```sh
//! cargo run -p nomsens-cli --example historian_data -- examples/historian
//! ```
//!
//! The loop is the paper's M2F scenario (plant 3.04/(960 s² + 33 s + 1), controller model
//! 3.04/(63.1 s + 1), ts = 15 s, DMC P = 32, M = 8, CV weight 550, the fast tuning's move
//! suppression as `cargo xtask reproduce-paper` calibrates it), run around an operating
//! point in engineering units: OP ≈ 30 %, PV ≈ 60 m³/h. The export has what real ones
//! have: ISO date-times (`2026-11-01 00:00:00`), tags `FIC101.SP`/`.OP`/`.PV`/`.MODE`, a
//! units row under the header, `;` delimiters with decimal commas, Gaussian measurement
//! noise on PV (σ = 0.02 m³/h, from a stored seed), and a manual period: from sample 700
//! to 999 the operator holds OP (with one move of +2 % at sample 800) and the set-point
//! tracks PV, as DCS set-point tracking does. The controller returns to automatic
//! bumplessly at sample 1000: it starts afresh around the OP and PV of that moment.
//! Everything is deterministic.

use std::fmt::Write as _;
use std::path::PathBuf;

use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{DmcConfig, Estimator, MimoDmc, ModelHorizon, WeightConvention};

const SAMPLE_TIME: f64 = 15.0;
const N_SAMPLES: usize = 2000;
const MANUAL: std::ops::Range<usize> = 700..1000;
const OPERATOR_MOVE_AT: usize = 800;
const OPERATOR_MOVE: f64 = 2.0;
const OP_OPERATING_POINT: f64 = 30.0;
const PV_OPERATING_POINT: f64 = 60.0;
const NOISE_SIGMA: f64 = 0.02;
/// The stored seed of the measurement noise.
const SEED: u64 = 0x4649_4331_3031; // "FIC101"
/// The fast tuning's move suppression as calibrated by `cargo xtask reproduce-paper`
/// (crates/scenarios/golden/summary.json, `calibration.fast`).
const MOVE_SUPPRESSION: f64 = 15778.794187655858;
/// 2026-11-01T00:00:00 in seconds since 1970.
const START: i64 = 1_793_491_200;

/// The set-point in automatic, in engineering units, after `segment_start` with its
/// initial value `initial`.
fn set_point(k: usize, initial: f64) -> f64 {
    match k {
        0..20 => initial,
        20..250 => 61.0,
        250..480 => 59.5,
        480..700 => 60.5,
        1000..1100 => initial,
        1100..1400 => 62.0,
        1400..1700 => 60.0,
        _ => 61.0,
    }
}

/// SplitMix64, then Box–Muller: standard normal numbers from a stored seed.
struct Noise {
    state: u64,
    spare: Option<f64>,
}

impl Noise {
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn uniform(&mut self) -> f64 {
        // 53 random bits in (0, 1].
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        if let Some(spare) = self.spare.take() {
            return spare;
        }
        let (a, b) = (self.uniform(), self.uniform());
        let radius = (-2.0 * a.ln()).sqrt();
        let angle = std::f64::consts::TAU * b;
        self.spare = Some(radius * angle.sin());
        radius * angle.cos()
    }
}

/// A discrete SISO system stepped one sample at a time (y(k) from u(k−1) and earlier).
struct Plant {
    num: Vec<f64>,
    den: Vec<f64>,
    inputs: Vec<f64>,
    outputs: Vec<f64>,
}

impl Plant {
    fn new(tf: &DiscreteTf) -> Result<Self, Box<dyn std::error::Error>> {
        let num = tf.delayed_num()?;
        let den = tf.den().to_vec();
        Ok(Self {
            inputs: vec![0.0; num.len()],
            outputs: vec![0.0; den.len()],
            num,
            den,
        })
    }

    /// The output at this sample, given the inputs applied so far.
    fn output(&self) -> f64 {
        let forced: f64 = self.num.iter().zip(&self.inputs).map(|(b, u)| b * u).sum();
        let free: f64 = self.den[1..]
            .iter()
            .zip(&self.outputs)
            .map(|(a, y)| a * y)
            .sum();
        forced - free
    }

    /// Applies u(k) after y(k) was measured.
    fn advance(&mut self, y: f64, u: f64) {
        self.outputs.rotate_right(1);
        self.outputs[0] = y;
        self.inputs.rotate_right(1);
        self.inputs[0] = u;
    }
}

fn iso(k: usize) -> String {
    let seconds = START + (k as f64 * SAMPLE_TIME) as i64;
    let days = seconds.div_euclid(86_400) - START.div_euclid(86_400);
    let in_day = seconds.rem_euclid(86_400);
    format!(
        "2026-11-{:02} {:02}:{:02}:{:02}",
        1 + days,
        in_day / 3600,
        in_day % 3600 / 60,
        in_day % 60
    )
}

/// A number with a decimal comma, to four decimals.
fn comma(value: f64) -> String {
    format!("{value:.4}").replace('.', ",")
}

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let directory = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("examples/historian"), PathBuf::from);
    std::fs::create_dir_all(&directory)?;
    let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])?.zoh(SAMPLE_TIME)?;
    let plant_tf = ContinuousTf::new(vec![3.04], vec![960.0, 33.0, 1.0])?.zoh(SAMPLE_TIME)?;
    let dmc = MimoDmc::siso(
        DmcConfig {
            prediction_horizon: 32,
            control_horizon: 8,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-6,
            cv_weight: 550.0,
            move_suppression: MOVE_SUPPRESSION,
            weight_convention: WeightConvention::Linear,
            estimator: Estimator::Bias,
            preview: false,
            constraints: None,
        },
        &model,
    )?;
    let mut plant = Plant::new(&plant_tf)?;
    let mut noise = Noise {
        state: SEED,
        spare: None,
    };
    let mut state = dmc.new_state()?;
    // The deviation origin of the running automatic segment: (OP, PV) when it began.
    let (mut u_origin, mut y_origin) = (0.0, 0.0);
    let mut u_held = 0.0;
    let mut segment_set_point = PV_OPERATING_POINT;
    let mut text =
        String::from("Timestamp;FIC101.SP;FIC101.OP;FIC101.PV;FIC101.MODE\n;m3/h;%;m3/h;\n");
    for k in 0..N_SAMPLES {
        // Deviation variables around the operating point.
        let y_true = plant.output();
        let y = y_true + NOISE_SIGMA * noise.normal();
        let manual = MANUAL.contains(&k);
        if k == MANUAL.end {
            // Back to automatic: a fresh controller around the OP and PV of this moment,
            // its set-point where tracking left it.
            state = dmc.new_state()?;
            u_origin = u_held;
            y_origin = y;
            segment_set_point = PV_OPERATING_POINT + y;
        }
        let (r, u) = if manual {
            let u = if k == OPERATOR_MOVE_AT {
                u_held + OPERATOR_MOVE
            } else {
                u_held
            };
            (y, u)
        } else {
            let r = set_point(k, segment_set_point) - PV_OPERATING_POINT;
            let u = u_origin + dmc.step(&mut state, &[y - y_origin], &[r - y_origin])?[0];
            (r, u)
        };
        u_held = u;
        plant.advance(y_true, u);
        let _ = writeln!(
            text,
            "{};{};{};{};{}",
            iso(k),
            comma(PV_OPERATING_POINT + r),
            comma(OP_OPERATING_POINT + u),
            comma(PV_OPERATING_POINT + y),
            if manual { "MAN" } else { "AUTO" }
        );
    }
    let path = directory.join("fic101.csv");
    std::fs::write(&path, text)?;
    println!("wrote {N_SAMPLES} samples to {}", path.display());
    Ok(())
}
