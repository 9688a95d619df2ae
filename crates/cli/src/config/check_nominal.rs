//! The checks of a SISO `[nominal]` table: where S0 comes from (a DMC's linear
//! realisation, a nominal closed-loop simulation to identify T0 from, or given T0 or S0).

use nomsens_mpc::{DmcConfig, Estimator, ModelHorizon};

use super::MAX_IDENTIFY_ORDER;
use super::check::Checker;
use super::multivariable;
use super::raw::{
    EstimatorName, KindName, RawDmc, RawGiven, RawIdentify, RawNominal, Source, StructureName,
};
use super::spec::{GivenKind, GivenSpec, IdentifySpec, IdentifyStructure, NominalSpec};
use crate::error::Result;
use nomsens_lti::MAX_DELAY_SAMPLES;

pub(super) fn check_nominal(c: &Checker<'_>, nominal: RawNominal) -> Result<NominalSpec> {
    let hint = "\"dmc\", \"identify\", \"given\", \"offset_free_lq\" or \"controller\"";
    Ok(
        match c.required(nominal.source, "nominal", "source", hint)? {
            // Routed to the multivariable forms before this.
            Source::OffsetFreeLq | Source::Controller => unreachable_source(c)?,
            Source::Dmc => NominalSpec::Dmc(check_dmc(
                c,
                c.required(nominal.dmc, "nominal", "dmc", "a [nominal.dmc] table")?,
            )?),
            Source::Identify => NominalSpec::Identify(check_identify(
                c,
                c.required(
                    nominal.identify,
                    "nominal",
                    "identify",
                    "a [nominal.identify] table",
                )?,
            )?),
            Source::Given => NominalSpec::Given(check_given(
                c,
                c.required(nominal.given, "nominal", "given", "a [nominal.given] table")?,
            )?),
        },
    )
}

fn unreachable_source(c: &Checker<'_>) -> Result<NominalSpec> {
    Err(c.invalid(
        "nominal.source",
        "needs the multivariable forms of [data] and [model]",
    ))
}

fn check_dmc(c: &Checker<'_>, dmc: RawDmc) -> Result<DmcConfig> {
    const T: &str = "nominal.dmc";
    let prediction_horizon = c.required(dmc.prediction_horizon, T, "prediction_horizon", "P")?;
    let control_horizon = c.required(dmc.control_horizon, T, "control_horizon", "M")?;
    if control_horizon == 0 || control_horizon > prediction_horizon {
        return Err(c.invalid(
            "nominal.dmc.control_horizon",
            format!(
                "must be between 1 and prediction_horizon = {prediction_horizon}, got {control_horizon}"
            ),
        ));
    }
    let weight_convention = c.required(
        dmc.weight_convention,
        T,
        "weight_convention",
        "\"linear\" (textbook DMC) or \"squared\" (MATLAB MPC Toolbox), which read the same weights differently",
    )?;
    let estimator = match dmc.estimator {
        EstimatorName::Bias => Estimator::Bias,
        EstimatorName::FilteredBias => Estimator::FilteredBias {
            gain: filtered_bias_gain(
                c,
                &dmc,
                "= \"filtered_bias\" needs exactly one of bias_gain (L in (0, 1]) or disturbance_to_noise_ratio (Kalman gain)",
            )?,
        },
    };
    if dmc.u_min.is_some() || dmc.u_max.is_some() {
        return Err(c.invalid(
            "nominal.dmc.u_min",
            "(and u_max) are for a multivariable loop; a SISO DMC's saturation is read from the record",
        ));
    }
    let scalar = |value: multivariable::Values, key: &str| match value {
        multivariable::Values::Scalar(v) => Ok(v),
        multivariable::Values::List(_) => Err(c.invalid(
            &format!("nominal.dmc.{key}"),
            "is a list, but the loop has one MV and one CV; give one number",
        )),
    };
    let cv_weight = scalar(
        c.required(dmc.cv_weight, T, "cv_weight", "the CV (output) weight")?,
        "cv_weight",
    )?;
    let move_suppression = scalar(
        c.required(dmc.move_suppression, T, "move_suppression", "λ")?,
        "move_suppression",
    )?;
    if !(move_suppression.is_finite() && move_suppression >= 0.0) {
        return Err(c.invalid(
            "nominal.dmc.move_suppression",
            format!("must be a non-negative number, got {move_suppression}"),
        ));
    }
    Ok(DmcConfig {
        prediction_horizon,
        control_horizon,
        model_horizon: dmc
            .model_horizon
            .map_or(ModelHorizon::Settled, ModelHorizon::Fixed),
        settling_tolerance: c.positive(dmc.settling_tolerance, "nominal.dmc.settling_tolerance")?,
        cv_weight: c.positive(cv_weight, "nominal.dmc.cv_weight")?,
        move_suppression,
        weight_convention,
        estimator,
        preview: dmc.preview,
        constraints: None,
    })
}

/// The gain L of `[nominal.dmc]`'s filtered bias, from `bias_gain` or from
/// `disturbance_to_noise_ratio` (the Kalman gain), checked to lie in (0, 1]; `neither`
/// is the requirement named when not exactly one is given.
pub(super) fn filtered_bias_gain(c: &Checker<'_>, dmc: &RawDmc, neither: &str) -> Result<f64> {
    let gain = match (dmc.bias_gain, dmc.disturbance_to_noise_ratio) {
        (Some(gain), None) => gain,
        (None, Some(ratio)) => nomsens_mpc::kalman_bias_gain(
            c.positive(ratio, "nominal.dmc.disturbance_to_noise_ratio")?,
        ),
        _ => return Err(c.invalid("nominal.dmc.estimator", neither)),
    };
    if !(gain > 0.0 && gain <= 1.0) {
        return Err(c.invalid(
            "nominal.dmc.bias_gain",
            format!("must be in (0, 1], got {gain}"),
        ));
    }
    Ok(gain)
}

fn check_identify(c: &Checker<'_>, identify: RawIdentify) -> Result<IdentifySpec> {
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
    Ok(IdentifySpec {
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
