//! The paper's case study as data: Tables 1–3, and the values of Tables 4 and 5.

use nomsens_lti::{ContinuousTf, DiscreteTf};

use crate::Result;

/// Sample time of every loop, seconds (Table 2).
pub const SAMPLE_TIME: f64 = 15.0;
/// Prediction horizon P (Table 2).
pub const PREDICTION_HORIZON: usize = 32;
/// Control horizon M (Table 2).
pub const CONTROL_HORIZON: usize = 8;
/// CV weight of both tunings (Table 2).
pub const CV_WEIGHT: f64 = 550.0;

/// One of Table 1's three models, all continuous first or second order without dead time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Model {
    /// 3.04/(63.1 s + 1): the controller's model in every scenario.
    One,
    /// 3.04/(960 s² + 33 s + 1): same gain, different dynamics.
    Two,
    /// 4/(80 s + 1): same initial slope (4/80 ≈ 3.04/63.1), different gain.
    Three,
}

impl Model {
    /// All three, in Table 1's order.
    pub const ALL: [Model; 3] = [Model::One, Model::Two, Model::Three];

    /// Numerator and denominator in descending powers of s.
    pub fn coefficients(self) -> (&'static [f64], &'static [f64]) {
        match self {
            Model::One => (&[3.04], &[63.1, 1.0]),
            Model::Two => (&[3.04], &[960.0, 33.0, 1.0]),
            Model::Three => (&[4.0], &[80.0, 1.0]),
        }
    }

    /// The continuous transfer function.
    pub fn continuous(self) -> ContinuousTf {
        let (num, den) = self.coefficients();
        ContinuousTf::new(num.to_vec(), den.to_vec()).expect("Table 1's models are valid")
    }

    /// The ZOH discretisation at the paper's sample time.
    pub fn discrete(self) -> Result<DiscreteTf> {
        Ok(self.continuous().zoh(SAMPLE_TIME)?)
    }

    /// A short label, "Model 1".
    pub fn label(self) -> &'static str {
        match self {
            Model::One => "Model 1",
            Model::Two => "Model 2",
            Model::Three => "Model 3",
        }
    }

    /// The transfer function as text, for legends.
    pub fn formula(self) -> &'static str {
        match self {
            Model::One => "3.04/(63.1s+1)",
            Model::Two => "3.04/(960s²+33s+1)",
            Model::Three => "4/(80s+1)",
        }
    }
}

/// Table 2's two tunings; they differ only in the move suppression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Tuning {
    /// Move suppression 50000.
    Slow,
    /// Move suppression 100.
    Fast,
}

impl Tuning {
    /// Both, slow first.
    pub const ALL: [Tuning; 2] = [Tuning::Slow, Tuning::Fast];

    /// Table 2's move suppression.
    pub fn literal_move_suppression(self) -> f64 {
        match self {
            Tuning::Slow => 50_000.0,
            Tuning::Fast => 100.0,
        }
    }

    /// "slow" or "fast".
    pub fn name(self) -> &'static str {
        match self {
            Tuning::Slow => "slow",
            Tuning::Fast => "fast",
        }
    }
}

/// A row of Table 3: the controller always uses Model 1; the plant and tuning vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Scenario {
    /// "BS", "BF", "M2S", "M2F", "M3S" or "M3F".
    pub id: &'static str,
    /// The plant.
    pub plant: Model,
    /// The tuning.
    pub tuning: Tuning,
}

impl Scenario {
    /// The base case of the same tuning (plant = model).
    pub fn base(&self) -> Scenario {
        match self.tuning {
            Tuning::Slow => SCENARIOS[0],
            Tuning::Fast => SCENARIOS[1],
        }
    }

    /// True for BS and BF.
    pub fn is_base(&self) -> bool {
        self.plant == Model::One
    }

    /// The scenario of Table 3 with this id.
    pub fn by_id(id: &str) -> Result<Scenario> {
        SCENARIOS
            .iter()
            .copied()
            .find(|s| s.id == id)
            .ok_or_else(|| crate::Error::UnknownScenario { id: id.to_owned() })
    }
}

/// Table 3, in its order.
pub const SCENARIOS: [Scenario; 6] = [
    Scenario {
        id: "BS",
        plant: Model::One,
        tuning: Tuning::Slow,
    },
    Scenario {
        id: "BF",
        plant: Model::One,
        tuning: Tuning::Fast,
    },
    Scenario {
        id: "M2S",
        plant: Model::Two,
        tuning: Tuning::Slow,
    },
    Scenario {
        id: "M2F",
        plant: Model::Two,
        tuning: Tuning::Fast,
    },
    Scenario {
        id: "M3S",
        plant: Model::Three,
        tuning: Tuning::Slow,
    },
    Scenario {
        id: "M3F",
        plant: Model::Three,
        tuning: Tuning::Fast,
    },
];

/// Table 4: the paper's Ivar of the four mismatch scenarios.
pub const TABLE4_IVAR: [(&str, f64); 4] =
    [("M2S", 0.94), ("M2F", 1.12), ("M3S", 0.86), ("M3F", 0.96)];

/// Table 5: the paper's SQR, (scenario, Badwe et al. 2010, proposed method).
pub const TABLE5_SQR: [(&str, f64, f64); 4] = [
    ("M2S", 83.53, 0.8163),
    ("M2F", 118.5, 9.582),
    ("M3S", 9.302, 3.011),
    ("M3F", 57.92, 19.06),
];

/// The paper's Ivar for a scenario id, if Table 4 has it.
pub fn paper_ivar(id: &str) -> Option<f64> {
    TABLE4_IVAR.iter().find(|(s, _)| *s == id).map(|(_, v)| *v)
}
