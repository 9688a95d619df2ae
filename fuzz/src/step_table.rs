//! Target `step_table`: a DMC's step-response table as `[model] step_response` reads it.

use std::path::Path;

use nomsens_files::Error;
use nomsens_pipeline::ModelSpec;

use super::{assert_bounded, assert_finite, write_scratch};

/// Target `step_table`: byte 0 chooses the loop's names (`y` and `u`; `y1`, `y2` and `u1`,
/// `u2`; `y` and `u1`, `u2`; or `y1`, `y2`, `u` and the measured disturbance `d`), the rest
/// is the step-response table. An `Ok` holds p × (m + q) channels of one length with finite coefficients, and the model built from it either
/// simulates ŷ finitely on a step test or fails with a bounded message.
pub fn check_step_table(scratch: &Path, data: &[u8]) {
    let (shape, table) = data
        .split_first()
        .map_or((0, &[][..]), |(b, rest)| (*b, rest));
    let (cvs, mvs, dvs): (&[&str], &[&str], &[&str]) = match shape % 4 {
        0 => (&["y"], &["u"], &[]),
        1 => (&["y1", "y2"], &["u1", "u2"], &[]),
        2 => (&["y"], &["u1", "u2"], &[]),
        _ => (&["y1", "y2"], &["u"], &["d"]),
    };
    let names = |n: &[&str]| -> Vec<String> { n.iter().map(|s| s.to_string()).collect() };
    let path = write_scratch(scratch, "steps.csv", table);
    let spec = match nomsens_files::steps::read_step_response(
        &path,
        &names(cvs),
        (&names(mvs), &names(dvs)),
        &[],
    ) {
        Ok(spec) => spec,
        Err(error) => return assert_bounded(&error),
    };
    let ModelSpec::StepResponse { steps, .. } = &spec else {
        panic!("a step-response table read as another model: {spec:?}");
    };
    assert_eq!(steps.len(), cvs.len(), "rows of CVs");
    let length = steps[0][0].len();
    for row in steps {
        assert_eq!(row.len(), mvs.len() + dvs.len(), "columns of MVs and DVs");
        for s in row {
            assert_eq!(s.len(), length, "channels of one length");
            assert_finite("a step-response coefficient", s);
        }
    }
    match nomsens_pipeline::Model::new(&spec, 1.0) {
        Ok(model) => {
            let u: Vec<Vec<f64>> = (0..mvs.len() + dvs.len())
                .map(|j| {
                    (0..64)
                        .map(|k| f64::from(u8::from(k >= 4 * (j + 1))))
                        .collect()
                })
                .collect();
            let views: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
            if let Ok(y_hat) = model.nominal().simulate_channels(&views) {
                for y in &y_hat {
                    assert_finite("ŷ of a step-response model", y);
                }
            }
        }
        Err(source) => assert_bounded(&Error::Pipeline { path, source }),
    }
}
