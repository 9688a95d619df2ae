//! The high-order kernel: G0 and S0 as two single-input stages over cache-sized chunks.
//!
//! Lifting the two-input system of order n_g + n_s costs about n²/L + 3n + 2L
//! multiply-adds per sample; lifting each stage on its own costs n_i²/L + 2n_i + L each,
//! which for the DMC-like loop (60 + 61 states) is about 40 % less. The stages exchange
//! y − ŷ through a chunk-sized buffer that stays in cache, so memory traffic is still one
//! read of u and y and one write of y0.

use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut, DVector};
use nomsens_lti::DiscreteSs;

use crate::realise::{MAX_LIFTING_GROWTH, power_growth};

/// Stages of at most this many states run the plain recursion (lifting does not pay).
const RECURSION_MAX_STATES: usize = 8;

/// Blocks per chunk of the longer-block stage: the workspace holds this many states.
const CHUNK_BLOCKS: usize = 32;

/// Relative cost of one multiply-add of the serial state step (a matrix-vector product
/// per block) against one of the matrix-matrix products, which run at several times the
/// rate on the same core.
const STATE_STEP_WEIGHT: f64 = 4.0;

/// Samples per block for a stage with state matrix `a`: the L in [16, 256], a multiple
/// of 8 to keep the products on whole panels, that minimises the cost per sample
/// w·n·c(L)/L (state step over the c(L) non-zero columns of A^L) + 2n (drive and
/// observation) + L (Toeplitz). For a dense A^L this is L = 2n; for a realisation with a
/// nilpotent part it is the shortest L past which that part of A^L vanishes.
fn block_len_for(a: &DMatrix<f64>) -> usize {
    let n = a.nrows();
    let mut power = a.clone();
    let mut best = (f64::INFINITY, 16);
    for len in 1..=256usize {
        if len > 1 {
            power = &power * a;
        }
        if len % 8 != 0 || len < 16 {
            continue;
        }
        let columns = (0..n)
            .filter(|&j| power.column(j).iter().any(|&v| v != 0.0))
            .count();
        let cost =
            STATE_STEP_WEIGHT * (n * columns) as f64 / len as f64 + 2.0 * n as f64 + len as f64;
        if cost < best.0 {
            best = (cost, len);
        }
    }
    best.1
}

/// The lifted SISO system over blocks of L samples: y_blk = O·x + H·u_blk,
/// x⁺ = A^L·x + R·u_blk.
#[derive(Debug, Clone)]
struct Lifted {
    obs: DMatrix<f64>,
    reach: DMatrix<f64>,
    toeplitz: DMatrix<f64>,
    a_pow: DMatrix<f64>,
    /// The columns of A^L that are not identically zero. The state step is the one
    /// serial part of the lifted update; realisations with a nilpotent part (the shift
    /// register of an FIR or step-response model, as in DMC) have A^L = 0 there once L
    /// exceeds the register's length, so skipping those columns turns an n² step into
    /// one of n × (number of other states).
    a_pow_columns: Vec<usize>,
}

impl Lifted {
    fn new(sys: &DiscreteSs, len: usize) -> Self {
        let n = sys.n_states();
        let a = sys.a();
        let mut obs = DMatrix::zeros(len, n);
        let mut row = sys.c().clone();
        for i in 0..len {
            obs.row_mut(i).copy_from(&row);
            row = &row * a;
        }
        let mut reach = DMatrix::zeros(n, len);
        let mut col = sys.b().column(0).into_owned();
        for j in (0..len).rev() {
            reach.column_mut(j).copy_from(&col);
            col = a * &col;
        }
        // Markov parameters h_0 = D, h_k = C A^(k−1) B = obs[k−1]·B.
        let mut markov = vec![sys.d()[(0, 0)]];
        markov.extend((0..len - 1).map(|k| obs.row(k).dot(&sys.b().column(0).transpose())));
        let toeplitz = DMatrix::from_fn(len, len, |i, j| if i >= j { markov[i - j] } else { 0.0 });
        let mut a_pow = DMatrix::identity(n, n);
        for _ in 0..len {
            a_pow = &a_pow * a;
        }
        let a_pow_columns = (0..n)
            .filter(|&j| a_pow.column(j).iter().any(|&v| v != 0.0))
            .collect();
        Self {
            obs,
            reach,
            toeplitz,
            a_pow,
            a_pow_columns,
        }
    }

    /// x_next = A^L·x + drive, over the non-zero columns of A^L only.
    fn state_step(&self, x: &[f64], drive: &[f64], x_next: &mut [f64]) {
        x_next.copy_from_slice(drive);
        for &j in &self.a_pow_columns {
            let xj = x[j];
            let column = self.a_pow.column(j);
            for (next, &a) in x_next.iter_mut().zip(column.iter()) {
                *next += a * xj;
            }
        }
    }
}

/// One stage: a SISO system, lifted or not.
#[derive(Debug, Clone)]
struct Stage {
    system: DiscreteSs,
    lifted: Option<Lifted>,
}

/// The per-call workspace of one stage.
struct StageState {
    x: DVector<f64>,
    x_next: DVector<f64>,
    drive: DMatrix<f64>,
    states: DMatrix<f64>,
    next: Vec<f64>,
}

impl Stage {
    fn new(system: &DiscreteSs) -> Option<Self> {
        let n = system.n_states();
        let lifted = if n <= RECURSION_MAX_STATES {
            None
        } else {
            let len = block_len_for(system.a());
            if power_growth(system.a(), len) > MAX_LIFTING_GROWTH {
                return None;
            }
            Some(Lifted::new(system, len))
        };
        Some(Self {
            system: system.clone(),
            lifted,
        })
    }

    /// Samples per block (1 for the recursion).
    fn len(&self) -> usize {
        self.lifted.as_ref().map_or(1, |l| l.toeplitz.nrows())
    }

    /// The workspace for chunks of `chunk` samples (a multiple of the block length).
    fn workspace(&self, chunk: usize) -> StageState {
        let n = self.system.n_states();
        let n_blocks = if self.lifted.is_some() {
            chunk / self.len()
        } else {
            0
        };
        StageState {
            x: DVector::zeros(n),
            x_next: DVector::zeros(n),
            drive: DMatrix::zeros(n, n_blocks),
            states: DMatrix::zeros(n, n_blocks),
            next: vec![0.0; n],
        }
    }

    /// Runs `input` (whole blocks when lifted, except for the record's last chunk) into
    /// `output`, carrying the state in `ws`.
    fn run(&self, input: &[f64], output: &mut [f64], ws: &mut StageState) {
        let len = self.len();
        let n_full = match &self.lifted {
            Some(lifted) => {
                let n_blocks = input.len() / len;
                if n_blocks > 0 {
                    let n_full = n_blocks * len;
                    let u_mat = DMatrixView::from_slice(&input[..n_full], len, n_blocks);
                    let mut drive = ws.drive.columns_mut(0, n_blocks);
                    drive.gemm(1.0, &lifted.reach, &u_mat, 0.0);
                    for j in 0..n_blocks {
                        ws.states.column_mut(j).copy_from(&ws.x);
                        lifted.state_step(
                            ws.x.as_slice(),
                            drive.column(j).as_slice(),
                            ws.x_next.as_mut_slice(),
                        );
                        std::mem::swap(&mut ws.x, &mut ws.x_next);
                    }
                    let mut out_mat =
                        DMatrixViewMut::from_slice(&mut output[..n_full], len, n_blocks);
                    out_mat.gemm(1.0, &lifted.toeplitz, &u_mat, 0.0);
                    out_mat.gemm(1.0, &lifted.obs, &ws.states.columns(0, n_blocks), 1.0);
                }
                n_blocks * len
            }
            None => 0,
        };
        self.recursion(&input[n_full..], &mut output[n_full..], ws);
    }

    fn recursion(&self, input: &[f64], output: &mut [f64], ws: &mut StageState) {
        let sys = &self.system;
        let n = sys.n_states();
        let (a, b, c, d) = (sys.a(), sys.b(), sys.c(), sys.d()[(0, 0)]);
        let x = ws.x.as_mut_slice();
        for (out, &uk) in output.iter_mut().zip(input) {
            let mut acc = d * uk;
            for i in 0..n {
                acc += c[(0, i)] * x[i];
            }
            *out = acc;
            for i in 0..n {
                ws.next[i] = b[(i, 0)] * uk;
            }
            for j in 0..n {
                let xj = x[j];
                for (i, next_i) in ws.next.iter_mut().enumerate() {
                    *next_i += a[(i, j)] * xj;
                }
            }
            x.copy_from_slice(&ws.next);
        }
    }
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// G0 then S0, chunk by chunk.
#[derive(Debug, Clone)]
pub(crate) struct Split {
    /// Samples per chunk: a common multiple of both stages' block lengths.
    len: usize,
    model: Stage,
    sensitivity: Stage,
}

impl Split {
    /// The split kernel, when each stage is small or accurately liftable.
    pub(crate) fn new(model: &DiscreteSs, sensitivity: &DiscreteSs) -> Option<Self> {
        let (model, sensitivity) = (Stage::new(model)?, Stage::new(sensitivity)?);
        // A chunk holds whole blocks of both stages, so that only the record's last chunk
        // has a tail for the recursion.
        let (a, b) = (model.len(), sensitivity.len());
        let lcm = a / gcd(a, b) * b;
        let len = lcm * (CHUNK_BLOCKS * a.max(b)).div_ceil(lcm);
        Some(Self {
            len,
            model,
            sensitivity,
        })
    }

    /// y0 = y − S0·(y − G0·u), with `check` called on each chunk of (u, y, start) first.
    pub(crate) fn run<E>(
        &self,
        input: &[f64],
        output: &[f64],
        nominal_output: &mut [f64],
        mut check: impl FnMut(&[f64], &[f64], usize) -> Result<(), E>,
    ) -> Result<(), E> {
        let chunk = self.len;
        let mut model_ws = self.model.workspace(chunk);
        let mut sensitivity_ws = self.sensitivity.workspace(chunk);
        let mut error = vec![0.0; chunk.min(input.len())];
        for (chunk_idx, ((u, y), out)) in input
            .chunks(chunk)
            .zip(output.chunks(chunk))
            .zip(nominal_output.chunks_mut(chunk))
            .enumerate()
        {
            check(u, y, chunk_idx * chunk)?;
            let error = &mut error[..u.len()];
            self.model.run(u, error, &mut model_ws);
            error.iter_mut().zip(y).for_each(|(e, y)| *e = y - *e);
            self.sensitivity.run(error, out, &mut sensitivity_ws);
            out.iter_mut().zip(y).for_each(|(o, y)| *o = y - *o);
        }
        Ok(())
    }
}
