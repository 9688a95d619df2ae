//! Bad input gets a typed error naming the field, never a panic.

use nomsens_lti::{
    Continuous, ContinuousTf, DMatrix, Discrete, DiscreteTf, Error, Method, StateSpace,
};

fn check(result: Result<impl std::fmt::Debug, Error>, expected: Error, message_names: &str) {
    let err = result.expect_err("bad input must be rejected");
    assert_eq!(err, expected);
    let message = err.to_string();
    assert!(
        message.contains(message_names),
        "message {message:?} must name {message_names:?}"
    );
}

#[test]
fn transfer_function_coefficients() {
    check(
        ContinuousTf::new(vec![1.0], vec![]),
        Error::EmptyPolynomial { field: "den" },
        "den",
    );
    check(
        ContinuousTf::new(vec![], vec![1.0]),
        Error::EmptyPolynomial { field: "num" },
        "num",
    );
    check(
        ContinuousTf::new(vec![1.0], vec![0.0, 0.0]),
        Error::ZeroPolynomial { field: "den" },
        "den",
    );
    check(
        ContinuousTf::new(vec![1.0], vec![0.0, 1.0]),
        Error::LeadingZero { field: "den" },
        "den[0]",
    );
    check(
        DiscreteTf::new(vec![1.0], vec![0.0, 1.0], 1.0),
        Error::LeadingZero { field: "den" },
        "den[0]",
    );
    check(
        DiscreteTf::new(vec![1.0], vec![1.0, f64::INFINITY], 1.0),
        Error::NonFinite {
            field: "den",
            index: 1,
            value: f64::INFINITY,
        },
        "den[1]",
    );
}

/// NaN never equals itself, so the non-finite numerator is matched by its fields.
#[test]
fn nan_coefficient_names_field_and_index() {
    match ContinuousTf::new(vec![1.0, f64::NAN], vec![1.0, 1.0]) {
        Err(Error::NonFinite {
            field: "num",
            index: 1,
            value,
        }) => assert!(value.is_nan()),
        other => panic!("expected NonFinite num[1], got {other:?}"),
    }
}

#[test]
fn sample_time_and_dead_time() {
    for ts in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = DiscreteTf::new(vec![1.0], vec![1.0], ts).unwrap_err();
        assert!(
            matches!(err, Error::InvalidSampleTime { .. }),
            "{ts}: {err:?}"
        );
        assert!(err.to_string().contains("sample time"));
        let g = ContinuousTf::new(vec![1.0], vec![1.0, 1.0]).unwrap();
        assert!(matches!(g.zoh(ts), Err(Error::InvalidSampleTime { .. })));
        assert!(matches!(
            Discrete::new(ts),
            Err(Error::InvalidSampleTime { .. })
        ));
    }
    for dead in [-0.1, f64::NAN, f64::INFINITY] {
        let g = ContinuousTf::new(vec![1.0], vec![1.0, 1.0]).unwrap();
        let err = g.with_dead_time(dead).unwrap_err();
        assert!(matches!(err, Error::InvalidDeadTime { .. }));
        assert!(err.to_string().contains("dead time"));
    }
}

#[test]
fn improper_where_proper_is_needed() {
    let g = ContinuousTf::new(vec![1.0, 0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let expected = Error::Improper {
        num_degree: 2,
        den_degree: 1,
    };
    check(g.zoh(1.0), expected.clone(), "improper");
    check(
        g.discretize(1.0, Method::Tustin),
        expected.clone(),
        "improper",
    );
    check(g.to_ss(), expected, "improper");
}

#[test]
fn tustin_rejects_fractional_dead_time() {
    let g = ContinuousTf::new(vec![1.0], vec![1.0, 1.0])
        .unwrap()
        .with_dead_time(0.25)
        .unwrap();
    let err = g.tustin(0.1).unwrap_err();
    assert!(matches!(
        err,
        Error::FractionalDelay {
            method: "Tustin",
            ..
        }
    ));
    // A whole number of samples is fine.
    let g = ContinuousTf::new(vec![1.0], vec![1.0, 1.0])
        .unwrap()
        .with_dead_time(0.3)
        .unwrap();
    assert_eq!(g.tustin(0.1).unwrap().delay(), 3);
}

#[test]
fn state_space_shapes() {
    let a = DMatrix::<f64>::zeros(2, 2);
    let b = DMatrix::<f64>::zeros(2, 1);
    let c = DMatrix::<f64>::zeros(1, 2);
    let d = DMatrix::<f64>::zeros(1, 1);
    check(
        StateSpace::new(
            DMatrix::zeros(2, 3),
            b.clone(),
            c.clone(),
            d.clone(),
            Continuous,
        ),
        Error::ShapeMismatch {
            field: "a",
            expected: (2, 2),
            found: (2, 3),
        },
        "a has shape",
    );
    check(
        StateSpace::new(
            a.clone(),
            DMatrix::zeros(3, 1),
            c.clone(),
            d.clone(),
            Continuous,
        ),
        Error::ShapeMismatch {
            field: "b",
            expected: (2, 1),
            found: (3, 1),
        },
        "b has shape",
    );
    check(
        StateSpace::new(
            a.clone(),
            b.clone(),
            DMatrix::zeros(1, 3),
            d.clone(),
            Continuous,
        ),
        Error::ShapeMismatch {
            field: "c",
            expected: (1, 2),
            found: (1, 3),
        },
        "c has shape",
    );
    check(
        StateSpace::new(
            a.clone(),
            b.clone(),
            c.clone(),
            DMatrix::zeros(2, 1),
            Continuous,
        ),
        Error::ShapeMismatch {
            field: "d",
            expected: (1, 1),
            found: (2, 1),
        },
        "d has shape",
    );
    let mut bad = a.clone();
    bad[(1, 0)] = f64::NAN;
    match StateSpace::new(bad, b.clone(), c.clone(), d.clone(), Continuous) {
        Err(Error::NonFinite {
            field: "a",
            index: 1,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    let sys = StateSpace::new(a, b, c, d, Discrete::new(1.0).unwrap()).unwrap();
    check(
        sys.simulate(&[1.0, 2.0], &[0.0]),
        Error::LengthMismatch {
            field: "x0",
            expected: 2,
            found: 1,
        },
        "x0",
    );
    let mut y = vec![0.0; 3];
    check(
        sys.simulate_into(&[1.0, 2.0], &mut y, &mut [0.0, 0.0]),
        Error::LengthMismatch {
            field: "y",
            expected: 2,
            found: 3,
        },
        "y",
    );
}

#[test]
fn mismatched_sample_times_and_ill_posed_feedback() {
    let g = DiscreteTf::new(vec![1.0], vec![1.0, -0.5], 1.0).unwrap();
    let h = DiscreteTf::new(vec![1.0], vec![1.0, -0.5], 2.0).unwrap();
    check(
        g.series(&h),
        Error::SampleTimeMismatch {
            left: 1.0,
            right: 2.0,
        },
        "sample times differ",
    );
    let minus_one = DiscreteTf::gain(-1.0, 1.0).unwrap();
    let one = DiscreteTf::gain(1.0, 1.0).unwrap();
    check(
        one.feedback(&minus_one),
        Error::IllPosedFeedback,
        "ill-posed",
    );
    check(
        one.to_ss().unwrap().feedback(&minus_one.to_ss().unwrap()),
        Error::IllPosedFeedback,
        "ill-posed",
    );
}

#[test]
fn mimo_where_siso_is_needed() {
    let sys = StateSpace::new(
        DMatrix::zeros(1, 1),
        DMatrix::zeros(1, 2),
        DMatrix::zeros(1, 1),
        DMatrix::zeros(1, 2),
        Discrete::new(1.0).unwrap(),
    )
    .unwrap();
    let err = sys.to_tf().unwrap_err();
    assert!(matches!(
        err,
        Error::NotSiso {
            n_inputs: 2,
            n_outputs: 1,
            ..
        }
    ));
    // MIMO simulation itself is available.
    let y = sys
        .simulate_mimo(&DMatrix::from_element(4, 2, 1.0), &[0.0])
        .unwrap();
    assert_eq!(y.shape(), (4, 1));
}

/// Numbers in messages: the shortest form that reads back, in exponent form when very
/// large or very small, never every digit of a subnormal or of 1e300.
#[test]
fn numbers_in_messages_stay_short() {
    use nomsens_lti::number_text;
    let cases = [
        (0.5, "0.5"),
        (-11.0, "-11"),
        (0.0, "0"),
        (2.2250738585072014e-308, "2.2250738585072014e-308"),
        (-2.3913945739228737e299, "-2.3913945739228737e299"),
        (1e15, "1e15"),
        (f64::INFINITY, "inf"),
    ];
    for (x, text) in cases {
        assert_eq!(number_text(x), text);
        if x.is_finite() {
            assert_eq!(number_text(x).parse::<f64>().unwrap(), x);
        }
    }
}
