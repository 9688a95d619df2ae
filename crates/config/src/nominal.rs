//! The `[nominal]` table: where S0 comes from (the controller's realisation — DMC,
//! offset-free LQ or a given linear controller — or, for a 1 × 1 loop, a nominal
//! simulation to identify T0 from, or coefficients), and the MV limits.

use nomsens_lti::MAX_DELAY_SAMPLES;
use nomsens_mpc::{ModelHorizon, WeightConvention};
use nomsens_pipeline::{
    ControllerSpec, DmcEstimator, DmcSpec, GivenKind, GivenSpec, IdentifyStructure, Limits,
    LinearSpec, LqSpec, ModelSpec,
};

use crate::check::{Checker, bounded_states, limits, matrix, per_channel, rows_of};
use crate::error::Result;
use crate::raw::{
    EstimatorName, KindName, RawController, RawDmc, RawGiven, RawIdentify, RawNominal,
    RawOffsetFreeLq, Source, StructureName,
};
use crate::spec::{IdentifyFile, ModelSource, NominalConfig};

/// The largest order tried by automatic order selection of an identified T0.
pub const MAX_IDENTIFY_ORDER: usize = 30;

/// The nominal source and the MV limits, checked against the model and the loop's shape.
pub(crate) fn check_nominal(
    c: &Checker<'_>,
    nominal: RawNominal,
    model: &ModelSource,
    (p, m): (usize, usize),
) -> Result<(NominalConfig, Option<Limits>)> {
    let hint = "\"dmc\", \"offset_free_lq\", \"controller\", \"identify\" or \"given\"";
    let source = c.required(nominal.source, "nominal", "source", hint)?;
    let one_by_one = |name: &str| {
        if (p, m) == (1, 1) {
            Ok(())
        } else {
            Err(c.invalid(
                "nominal.source",
                format!("= \"{name}\" takes one r, u and y column (a 1 × 1 loop); for a multivariable loop use \"offset_free_lq\", \"controller\" or \"dmc\""),
            ))
        }
    };
    Ok(match source {
        Source::Dmc => {
            let raw = c.required(nominal.dmc, "nominal", "dmc", "a [nominal.dmc] table")?;
            if matches!(model, ModelSource::Given(ModelSpec::StateSpace { .. })) {
                return Err(c.invalid(
                    "nominal.source",
                    "= \"dmc\" needs the model as a transfer matrix (num, den, dead_time): DMC's step-response model comes from it",
                ));
            }
            check_dmc(c, raw, (p, m))?
        }
        Source::OffsetFreeLq => {
            let raw = c.required(
                nominal.offset_free_lq,
                "nominal",
                "offset_free_lq",
                "a [nominal.offset_free_lq] table",
            )?;
            check_lq(c, raw, model, (p, m))?
        }
        Source::Controller => {
            let raw = c.required(
                nominal.controller,
                "nominal",
                "controller",
                "a [nominal.controller] table",
            )?;
            check_controller(c, raw, (p, m))?
        }
        Source::Identify => {
            one_by_one("identify")?;
            let raw = c.required(
                nominal.identify,
                "nominal",
                "identify",
                "a [nominal.identify] table",
            )?;
            (NominalConfig::Identify(check_identify(c, raw)?), None)
        }
        Source::Given => {
            one_by_one("given")?;
            let raw = c.required(nominal.given, "nominal", "given", "a [nominal.given] table")?;
            (NominalConfig::Given(check_given(c, raw)?), None)
        }
    })
}

fn check_dmc(
    c: &Checker<'_>,
    dmc: RawDmc,
    (p, m): (usize, usize),
) -> Result<(NominalConfig, Option<Limits>)> {
    const T: &str = "nominal.dmc";
    let prediction_horizon = c.required(dmc.prediction_horizon, T, "prediction_horizon", "P")?;
    let control_horizon = c.required(dmc.control_horizon, T, "control_horizon", "M")?;
    if control_horizon == 0 || control_horizon > prediction_horizon {
        return Err(c.invalid(
            "nominal.dmc.control_horizon",
            format!("must be between 1 and prediction_horizon = {prediction_horizon}, got {control_horizon}"),
        ));
    }
    let weight_convention: WeightConvention = c.required(
        dmc.weight_convention,
        T,
        "weight_convention",
        "\"linear\" (textbook DMC) or \"squared\" (MATLAB MPC Toolbox), which read the same weights differently",
    )?;
    let estimator = match dmc.estimator {
        EstimatorName::Bias => DmcEstimator::Bias,
        EstimatorName::FilteredBias => {
            let gains = match (dmc.bias_gain.clone(), dmc.disturbance_to_noise_ratio) {
                (Some(gains), None) => {
                    per_channel(c, "nominal.dmc.bias_gain", gains, p, "one gain per CV")?
                }
                (None, Some(ratio)) => vec![
                    nomsens_mpc::kalman_bias_gain(c.positive(
                        ratio,
                        "nominal.dmc.disturbance_to_noise_ratio"
                    )?);
                    p
                ],
                _ => {
                    return Err(c.invalid(
                        "nominal.dmc.estimator",
                        "= \"filtered_bias\" needs exactly one of bias_gain (L in (0, 1], one or one per CV) or disturbance_to_noise_ratio (Kalman gain)",
                    ));
                }
            };
            if let Some(&gain) = gains.iter().find(|&&g| !(g > 0.0 && g <= 1.0)) {
                return Err(c.invalid(
                    "nominal.dmc.bias_gain",
                    format!("must be in (0, 1], got {}", crate::number(gain)),
                ));
            }
            DmcEstimator::FilteredBias { gains }
        }
    };
    let cv_weights = per_channel(
        c,
        "nominal.dmc.cv_weight",
        c.required(
            dmc.cv_weight,
            T,
            "cv_weight",
            "the CV (output) weight, one per CV",
        )?,
        p,
        "one per CV, in the order of data.y",
    )?;
    if let Some(&w) = cv_weights.iter().find(|&&w| w.is_nan() || w <= 0.0) {
        return Err(c.invalid(
            "nominal.dmc.cv_weight",
            format!("must be a positive number, got {}", crate::number(w)),
        ));
    }
    let move_suppressions = per_channel(
        c,
        "nominal.dmc.move_suppression",
        c.required(dmc.move_suppression, T, "move_suppression", "λ, one per MV")?,
        m,
        "one per MV, in the order of data.u",
    )?;
    if let Some(&l) = move_suppressions.iter().find(|&&l| l.is_nan() || l < 0.0) {
        return Err(c.invalid(
            "nominal.dmc.move_suppression",
            format!("must be a non-negative number, got {}", crate::number(l)),
        ));
    }
    let du_max = dmc
        .du_max
        .map(|v| {
            // `inf`: no move limit on that MV.
            crate::check::per_channel_with(
                c,
                "nominal.dmc.du_max",
                v,
                (m, "one per MV, in the order of data.u"),
                true,
            )
        })
        .transpose()?;
    if let Some(&limit) = du_max.iter().flatten().find(|&&v| v.is_nan() || v <= 0.0) {
        return Err(c.invalid(
            "nominal.dmc.du_max",
            format!(
                "must be a positive move per sample (inf for none), got {}",
                crate::number(limit)
            ),
        ));
    }
    let spec = DmcSpec {
        prediction_horizon,
        control_horizon,
        model_horizon: dmc
            .model_horizon
            .map_or(ModelHorizon::Settled, ModelHorizon::Fixed),
        settling_tolerance: c.positive(dmc.settling_tolerance, "nominal.dmc.settling_tolerance")?,
        cv_weights,
        move_suppressions,
        weight_convention,
        estimator,
        preview: dmc.preview,
        du_max,
    };
    Ok((
        NominalConfig::Controller(ControllerSpec::Dmc(spec)),
        limits(c, T, dmc.u_min, dmc.u_max, m)?,
    ))
}

fn check_lq(
    c: &Checker<'_>,
    lq: RawOffsetFreeLq,
    model: &ModelSource,
    (p, m): (usize, usize),
) -> Result<(NominalConfig, Option<Limits>)> {
    const T: &str = "nominal.offset_free_lq";
    let ModelSource::Given(ModelSpec::StateSpace { a, .. }) = model else {
        return Err(c.invalid(
            "nominal.source",
            "= \"offset_free_lq\" needs the model in state space (model.a, b, c, domain = \"discrete\")",
        ));
    };
    let n = a.nrows();
    let bd_rows = c.required(lq.bd, T, "bd", "the n × nd disturbance input matrix")?;
    let nd = bd_rows.first().map_or(0, Vec::len);
    let nd = bounded_states(c, "nominal.offset_free_lq.bd", nd)?;
    let bd = matrix(
        c,
        "nominal.offset_free_lq.bd",
        bd_rows,
        (n, nd),
        &format!("n × nd: n = {n} states, nd disturbances"),
    )?;
    let cd = matrix(
        c,
        "nominal.offset_free_lq.cd",
        c.required(lq.cd, T, "cd", "the p × nd disturbance output matrix")?,
        (p, nd),
        &format!("p × nd: p = {p} CVs, nd = {nd} disturbances from bd"),
    )?;
    let kalman_gain = matrix(
        c,
        "nominal.offset_free_lq.kalman_gain",
        c.required(
            lq.kalman_gain,
            T,
            "kalman_gain",
            "the (n + nd) × p predictor-form Kalman gain",
        )?,
        (n + nd, p),
        &format!("(n + nd) × p: {n} + {nd} augmented states, p = {p} CVs"),
    )?;
    let output_weight = matrix(
        c,
        "nominal.offset_free_lq.output_weight",
        c.required(lq.output_weight, T, "output_weight", "Qs, p × p")?,
        (p, p),
        "p × p: CVs",
    )?;
    let input_weight = matrix(
        c,
        "nominal.offset_free_lq.input_weight",
        c.required(lq.input_weight, T, "input_weight", "Rs, m × m")?,
        (m, m),
        "m × m: MVs",
    )?;
    Ok((
        NominalConfig::Controller(ControllerSpec::OffsetFreeLq(LqSpec {
            bd,
            cd,
            kalman_gain: nomsens_mpc::KalmanGain::Given(kalman_gain),
            output_weight,
            input_weight,
        })),
        limits(c, T, lq.u_min, lq.u_max, m)?,
    ))
}

fn check_controller(
    c: &Checker<'_>,
    raw: RawController,
    (p, m): (usize, usize),
) -> Result<(NominalConfig, Option<Limits>)> {
    const T: &str = "nominal.controller";
    let nc = rows_of(
        c,
        T,
        "a",
        &raw.a,
        "the controller's nc × nc state matrix ([] for none)",
    )?;
    let nc = bounded_states(c, "nominal.controller.a", nc)?;
    let key = |k: &str| format!("{T}.{k}");
    let states = format!("nc = {nc} controller states from a");
    let a = matrix(
        c,
        &key("a"),
        raw.a.unwrap_or_default(),
        (nc, nc),
        "nc × nc, square",
    )?;
    let b_r = matrix(
        c,
        &key("b_r"),
        c.required(raw.b_r, T, "b_r", "nc × p")?,
        (nc, p),
        &format!("nc × p: {states}, p = {p} set-points"),
    )?;
    let b_y = matrix(
        c,
        &key("b_y"),
        c.required(raw.b_y, T, "b_y", "nc × p")?,
        (nc, p),
        &format!("nc × p: {states}, p = {p} CVs"),
    )?;
    let cc = matrix(
        c,
        &key("c"),
        c.required(raw.c, T, "c", "m × nc")?,
        (m, nc),
        &format!("m × nc: m = {m} MVs, {states}"),
    )?;
    let d_r = matrix(
        c,
        &key("d_r"),
        c.required(raw.d_r, T, "d_r", "m × p")?,
        (m, p),
        &format!("m × p: m = {m} MVs, p = {p} set-points"),
    )?;
    let d_y = matrix(
        c,
        &key("d_y"),
        c.required(raw.d_y, T, "d_y", "m × p")?,
        (m, p),
        &format!("m × p: m = {m} MVs, p = {p} CVs"),
    )?;
    Ok((
        NominalConfig::Controller(ControllerSpec::Linear(LinearSpec {
            a,
            b_r,
            b_y,
            c: cc,
            d_r,
            d_y,
        })),
        limits(c, T, raw.u_min, raw.u_max, m)?,
    ))
}

fn check_identify(c: &Checker<'_>, identify: RawIdentify) -> Result<IdentifyFile> {
    let path = c.required(
        identify.path,
        "nominal.identify",
        "path",
        "a CSV of the nominal loop's simulated response (columns r, y)",
    )?;
    let structure = match identify.structure {
        StructureName::Arx => {
            if identify.length.is_some() {
                return Err(c.invalid(
                    "nominal.identify.length",
                    "is for structure = \"fir\"; an ARX model takes na, nb (and nk)",
                ));
            }
            match (identify.na, identify.nb) {
                (None, None) => IdentifyStructure::Arx {
                    orders: None,
                    nk: identify.nk,
                },
                (Some(na), Some(nb)) => {
                    if nb == 0 {
                        return Err(c.invalid(
                            "nominal.identify.nb",
                            "must be at least 1 (the number of numerator coefficients)",
                        ));
                    }
                    IdentifyStructure::Arx {
                        orders: Some((na, nb)),
                        nk: identify.nk,
                    }
                }
                _ => {
                    return Err(c.invalid(
                        "nominal.identify",
                        "with structure = \"arx\" give both na and nb (nk defaults to the model's delay), or neither for automatic selection",
                    ));
                }
            }
        }
        StructureName::Fir => {
            if identify.na.is_some() || identify.nb.is_some() {
                return Err(c.invalid(
                    "nominal.identify",
                    "with structure = \"fir\" give length (and nk), not na/nb",
                ));
            }
            if identify.length == Some(0) {
                return Err(c.invalid(
                    "nominal.identify.length",
                    "must be at least 1 (the number of FIR coefficients)",
                ));
            }
            IdentifyStructure::Fir {
                length: identify.length,
                nk: identify.nk,
            }
        }
    };
    if !(1..=MAX_IDENTIFY_ORDER).contains(&identify.max_order) {
        return Err(c.invalid(
            "nominal.identify.max_order",
            format!(
                "must be between 1 and {MAX_IDENTIFY_ORDER}, got {}",
                identify.max_order
            ),
        ));
    }
    Ok(IdentifyFile {
        path: c.resolve(&path),
        set_point: identify.r,
        output: identify.y,
        structure,
        max_order: identify.max_order,
    })
}

fn check_given(c: &Checker<'_>, given: RawGiven) -> Result<GivenSpec> {
    const T: &str = "nominal.given";
    let coefficients = "the coefficients in ascending powers of z^-1";
    if given.delay > MAX_DELAY_SAMPLES {
        return Err(c.invalid(
            "nominal.given.delay",
            format!(
                "= {} samples; at most {MAX_DELAY_SAMPLES} are supported",
                given.delay
            ),
        ));
    }
    Ok(GivenSpec {
        kind: match c.required(given.kind, T, "kind", "\"t0\" or \"s0\"")? {
            KindName::T0 => GivenKind::Complementary,
            KindName::S0 => GivenKind::Sensitivity,
        },
        num: c.required(given.num, T, "num", coefficients)?,
        den: c.required(given.den, T, "den", coefficients)?,
        delay: given.delay,
    })
}
