//! A solver-independent mixed-integer linear program: columns, rows, integrality.
//!
//! The formulations (P1, P2) build one of these; only `milp::highs_backend` turns it into a
//! HiGHS model, so swapping the MILP backend touches one file.

/// A column (decision variable) of a [`Milp`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Var(pub usize);

/// A row with its violation and terms, from [`Milp::worst_row`].
pub(crate) type WorstRow = (usize, f64, Vec<(usize, f64, f64)>);

/// `min c'x  s.t.  row_lo <= A x <= row_hi,  col_lo <= x <= col_hi,  x_i integer for flagged i`.
#[derive(Clone, Debug, Default)]
pub struct Milp {
    pub cost: Vec<f64>,
    pub col_lo: Vec<f64>,
    pub col_hi: Vec<f64>,
    pub integer: Vec<bool>,
    pub row_lo: Vec<f64>,
    pub row_hi: Vec<f64>,
    /// Row `r` holds `entries[row_start[r]..row_start[r + 1]]`.
    pub row_start: Vec<usize>,
    pub entries: Vec<(Var, f64)>,
    /// Constant added to the objective (reported, not optimised).
    pub objective_offset: f64,
}

impl Milp {
    pub fn new() -> Self {
        Self { row_start: vec![0], ..Default::default() }
    }

    pub fn add_col(&mut self, cost: f64, lo: f64, hi: f64) -> Var {
        self.cost.push(cost);
        self.col_lo.push(lo);
        self.col_hi.push(hi);
        self.integer.push(false);
        Var(self.cost.len() - 1)
    }

    pub fn add_binary(&mut self, cost: f64) -> Var {
        let v = self.add_col(cost, 0.0, 1.0);
        self.integer[v.0] = true;
        v
    }

    /// Adds `lo <= sum coef * var <= hi`; repeated columns are summed by the solver.
    pub fn add_row(&mut self, lo: f64, hi: f64, terms: &[(Var, f64)]) {
        self.entries.extend(terms.iter().copied().filter(|(_, c)| *c != 0.0));
        // Big-M sides like `B + eps - M` cancel to rounding noise (1e-15); HiGHS warns about such
        // "excessively small" sides, and they mean zero.
        let snap = |v: f64| if v.abs() < 1e-12 { 0.0 } else { v };
        self.row_lo.push(snap(lo));
        self.row_hi.push(snap(hi));
        self.row_start.push(self.entries.len());
    }

    pub fn add_le(&mut self, terms: &[(Var, f64)], hi: f64) {
        self.add_row(f64::NEG_INFINITY, hi, terms);
    }

    pub fn add_ge(&mut self, terms: &[(Var, f64)], lo: f64) {
        self.add_row(lo, f64::INFINITY, terms);
    }

    pub fn add_eq(&mut self, terms: &[(Var, f64)], rhs: f64) {
        self.add_row(rhs, rhs, terms);
    }

    pub fn num_cols(&self) -> usize {
        self.cost.len()
    }

    pub fn num_rows(&self) -> usize {
        self.row_lo.len()
    }

    pub fn num_binaries(&self) -> usize {
        self.integer.iter().filter(|b| **b).count()
    }

    pub fn row(&self, r: usize) -> &[(Var, f64)] {
        &self.entries[self.row_start[r]..self.row_start[r + 1]]
    }

    pub fn objective(&self, x: &[f64]) -> f64 {
        self.objective_offset + self.cost.iter().zip(x).map(|(c, v)| c * v).sum::<f64>()
    }

    /// The largest violation of any bound, row or integrality by `x` (0 when feasible).
    ///
    /// This is the check HiGHS applies to a user-supplied start before taking it as incumbent.
    pub fn max_violation(&self, x: &[f64]) -> f64 {
        if x.len() != self.num_cols() {
            return f64::INFINITY;
        }
        let mut worst: f64 = 0.0;
        for (i, v) in x.iter().enumerate() {
            if !v.is_finite() {
                return f64::INFINITY;
            }
            worst = worst.max(self.col_lo[i] - v).max(v - self.col_hi[i]);
            if self.integer[i] {
                worst = worst.max((v - v.round()).abs());
            }
        }
        for r in 0..self.num_rows() {
            let a: f64 = self.row(r).iter().map(|(c, k)| k * x[c.0]).sum();
            worst = worst.max(self.row_lo[r] - a).max(a - self.row_hi[r]);
        }
        worst
    }

    /// The worst-violated row: (row index, violation, its terms (column, coefficient, value)), for
    /// diagnostics.
    pub fn worst_row(&self, x: &[f64]) -> Option<WorstRow> {
        (0..self.num_rows())
            .map(|r| {
                let a: f64 = self.row(r).iter().map(|(c, k)| k * x[c.0]).sum();
                (r, (self.row_lo[r] - a).max(a - self.row_hi[r]))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(r, v)| (r, v, self.row(r).iter().map(|(c, k)| (c.0, *k, x[c.0])).collect()))
    }
}
