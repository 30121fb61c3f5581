//! The body genotype: a 5×5 grid of voxel types (SPEC §1).
//!
//! The text form `00300/01330/...` (5 rows of 5 digits, row 0 at the top) is the one
//! representation used in the database, the CLI and error messages, so parsing errors name the
//! row and column a user has to fix.

use crate::exit::{Exit, ExitClass};
use rand::{Rng, RngExt};
use std::fmt;
use thiserror::Error;

/// Side of the body grid.
pub const GRID: usize = 5;
/// Cells in the body grid.
pub const CELLS: usize = GRID * GRID;
/// Fewest non-empty voxels a valid body has.
pub const MIN_VOXELS: usize = 5;
/// Most non-empty voxels a valid body has.
pub const MAX_VOXELS: usize = CELLS;

/// A voxel type, with the code it has in the text form.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
#[repr(u8)]
pub enum Voxel {
    /// No voxel.
    #[default]
    Empty = 0,
    /// Passive and stiff.
    Rigid = 1,
    /// Passive and compliant.
    Soft = 2,
    /// Actuated along x: its top and bottom edges follow the action.
    Horizontal = 3,
    /// Actuated along y: its left and right edges follow the action.
    Vertical = 4,
}

impl Voxel {
    /// The four non-empty types, in code order.
    pub const FILLED: [Voxel; 4] = [
        Voxel::Rigid,
        Voxel::Soft,
        Voxel::Horizontal,
        Voxel::Vertical,
    ];

    /// The voxel of a text-form digit, if the digit is one.
    pub fn from_code(code: u8) -> Option<Voxel> {
        match code {
            0 => Some(Voxel::Empty),
            1 => Some(Voxel::Rigid),
            2 => Some(Voxel::Soft),
            3 => Some(Voxel::Horizontal),
            4 => Some(Voxel::Vertical),
            _ => None,
        }
    }

    /// The text-form digit.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// True for the two actuator types, which get a controller.
    pub fn is_actuator(self) -> bool {
        matches!(self, Voxel::Horizontal | Voxel::Vertical)
    }

    /// True for any type but empty.
    pub fn is_filled(self) -> bool {
        self != Voxel::Empty
    }
}

/// Why a text or a grid is not a valid body.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum BodyError {
    /// The text does not have 5 rows.
    #[error(
        "body `{text}` has {rows} rows separated by '/', expected 5 rows of 5 digits like 00300/01330/11111/01010/01010"
    )]
    RowCount {
        /// The text given.
        text: String,
        /// How many rows it has.
        rows: usize,
    },
    /// A row does not have 5 cells.
    #[error("body `{text}`: row {row} has {len} characters, expected 5 digits")]
    RowLength {
        /// The text given.
        text: String,
        /// 0-based row, counted from the top.
        row: usize,
        /// The length found.
        len: usize,
    },
    /// A cell is not a digit 0-4.
    #[error(
        "body `{text}`: row {row}, column {col} is '{found}', expected a digit 0-4 (0 empty, 1 rigid, 2 soft, 3 horizontal actuator, 4 vertical actuator)"
    )]
    BadCell {
        /// The text given.
        text: String,
        /// 0-based row.
        row: usize,
        /// 0-based column.
        col: usize,
        /// The character found.
        found: char,
    },
    /// Too few or too many voxels.
    #[error("body `{text}` has {count} voxels, a valid body has {MIN_VOXELS} to {MAX_VOXELS}")]
    Size {
        /// The body.
        text: String,
        /// The voxel count.
        count: usize,
    },
    /// The voxels are not all 4-connected.
    #[error(
        "body `{text}` is disconnected: the voxel at row {row}, column {col} is not orthogonally connected to the voxel at row {first_row}, column {first_col}"
    )]
    Disconnected {
        /// The body.
        text: String,
        /// Row of a voxel cut off from the first one.
        row: usize,
        /// Column of that voxel.
        col: usize,
        /// Row of the first voxel in row-major order.
        first_row: usize,
        /// Column of the first voxel.
        first_col: usize,
    },
    /// There is no actuator voxel.
    #[error("body `{text}` has no actuator voxel (type 3 or 4), so nothing can move it")]
    NoActuator {
        /// The body.
        text: String,
    },
}

/// A body the user wrote or a scenario names: the user's input.
impl ExitClass for BodyError {
    fn exit_class(&self) -> Exit {
        Exit::Usage
    }
}

/// A body genotype. Always valid when built by [`Body::parse`], [`Body::random`] or
/// [`Body::mutate`]; [`Body::from_cells`] checks.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Body {
    cells: [Voxel; CELLS],
}

impl fmt::Debug for Body {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Body({self})")
    }
}

impl fmt::Display for Body {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&text_of(&self.cells))
    }
}

impl std::str::FromStr for Body {
    type Err = BodyError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Body::parse(s)
    }
}

fn text_of(cells: &[Voxel; CELLS]) -> String {
    let mut s = String::with_capacity(CELLS + GRID - 1);
    for r in 0..GRID {
        if r > 0 {
            s.push('/');
        }
        for c in 0..GRID {
            s.push((b'0' + cells[r * GRID + c].code()) as char);
        }
    }
    s
}

impl Body {
    /// Parses and validates the text form.
    pub fn parse(text: &str) -> Result<Body, BodyError> {
        let text_owned = || text.to_string();
        let rows: Vec<&str> = text.trim().split('/').collect();
        if rows.len() != GRID {
            return Err(BodyError::RowCount {
                text: text_owned(),
                rows: rows.len(),
            });
        }
        let mut cells = [Voxel::Empty; CELLS];
        for (r, row) in rows.iter().enumerate() {
            let chars: Vec<char> = row.chars().collect();
            if chars.len() != GRID {
                return Err(BodyError::RowLength {
                    text: text_owned(),
                    row: r,
                    len: chars.len(),
                });
            }
            for (c, ch) in chars.iter().enumerate() {
                let v = ch
                    .to_digit(10)
                    .and_then(|d| Voxel::from_code(d as u8))
                    .ok_or(BodyError::BadCell {
                        text: text_owned(),
                        row: r,
                        col: c,
                        found: *ch,
                    })?;
                cells[r * GRID + c] = v;
            }
        }
        Body::from_cells(cells)
    }

    /// Builds a body from row-major cells, checking validity.
    pub fn from_cells(cells: [Voxel; CELLS]) -> Result<Body, BodyError> {
        validate(&cells)?;
        Ok(Body { cells })
    }

    /// The voxel at (row, col), row 0 at the top.
    pub fn get(&self, row: usize, col: usize) -> Voxel {
        self.cells[row * GRID + col]
    }

    /// The voxel at (row, col) where either may be out of the grid (then empty).
    pub fn get_signed(&self, row: isize, col: isize) -> Voxel {
        if row < 0 || col < 0 || row >= GRID as isize || col >= GRID as isize {
            Voxel::Empty
        } else {
            self.get(row as usize, col as usize)
        }
    }

    /// Row-major cells.
    pub fn cells(&self) -> &[Voxel; CELLS] {
        &self.cells
    }

    /// Number of non-empty voxels.
    pub fn voxel_count(&self) -> usize {
        self.cells.iter().filter(|v| v.is_filled()).count()
    }

    /// (row, col) of every actuator voxel in row-major order: the order of controller inputs,
    /// actions and the critic's concatenated input.
    pub fn actuators(&self) -> Vec<(usize, usize)> {
        (0..CELLS)
            .filter(|&i| self.cells[i].is_actuator())
            .map(|i| (i / GRID, i % GRID))
            .collect()
    }

    /// The left-right mirror image (columns reversed); a valid body mirrors to a valid body.
    pub fn mirror(&self) -> Body {
        let mut cells = [Voxel::Empty; CELLS];
        for r in 0..GRID {
            for c in 0..GRID {
                cells[r * GRID + (GRID - 1 - c)] = self.cells[r * GRID + c];
            }
        }
        Body { cells }
    }

    /// A random body (SPEC §1): size n ~ U{10..20}, one actuator seed voxel, then random voxels
    /// grown on empty cells orthogonally adjacent to the body.
    pub fn random<R: Rng + ?Sized>(rng: &mut R) -> Body {
        let n = rng.random_range(10..=20usize);
        let mut cells = [Voxel::Empty; CELLS];
        let start = rng.random_range(0..CELLS);
        cells[start] = if rng.random_bool(0.5) {
            Voxel::Horizontal
        } else {
            Voxel::Vertical
        };
        for _ in 1..n {
            let frontier = frontier(&cells);
            let cell = frontier[rng.random_range(0..frontier.len())];
            cells[cell] = Voxel::FILLED[rng.random_range(0..4)];
        }
        debug_assert!(validate(&cells).is_ok());
        Body { cells }
    }

    /// A mutated copy (SPEC §1) with lamarck's default reading, [`BodyMutation::Redraw`].
    pub fn mutate<R: Rng + ?Sized>(&self, rng: &mut R) -> Body {
        self.mutate_with(BodyMutation::Redraw, rng)
    }

    /// A mutated copy (SPEC §1): one operator from {add, change, delete} applied k ~ U{0..3}
    /// times. k = 0 returns the body. What happens when a result would be invalid is the
    /// `mode` (see [`BodyMutation`]).
    pub fn mutate_with<R: Rng + ?Sized>(&self, mode: BodyMutation, rng: &mut R) -> Body {
        match mode {
            BodyMutation::Redraw => self.mutate_redraw(rng),
            BodyMutation::RetryEach => self.mutate_retry_each(rng),
        }
    }

    fn mutate_redraw<R: Rng + ?Sized>(&self, rng: &mut R) -> Body {
        loop {
            let op = rng.random_range(0..3u8);
            let k = rng.random_range(0..=3usize);
            let mut cells = self.cells;
            let mut applied = true;
            for _ in 0..k {
                match op {
                    0 => {
                        let f = frontier(&cells);
                        if f.is_empty() {
                            applied = false;
                            break;
                        }
                        let cell = f[rng.random_range(0..f.len())];
                        cells[cell] = Voxel::FILLED[rng.random_range(0..4)];
                    }
                    1 => {
                        let filled = filled_cells(&cells);
                        let cell = filled[rng.random_range(0..filled.len())];
                        let others: Vec<Voxel> = Voxel::FILLED
                            .iter()
                            .copied()
                            .filter(|&v| v != cells[cell])
                            .collect();
                        cells[cell] = others[rng.random_range(0..others.len())];
                    }
                    _ => {
                        let filled = filled_cells(&cells);
                        if filled.len() <= 1 {
                            applied = false;
                            break;
                        }
                        let cell = filled[rng.random_range(0..filled.len())];
                        cells[cell] = Voxel::Empty;
                    }
                }
            }
            if applied && validate(&cells).is_ok() {
                return Body { cells };
            }
        }
    }

    /// The authors' reading (`robot/body.py:mutate`): the operator and k are redrawn only when
    /// the size bound would break (add past [`MAX_VOXELS`], delete below [`MIN_VOXELS`]), and
    /// each single operation is drawn uniformly from the ones that keep the body valid, which
    /// is what their per-operation rejection loops sample. Should no single operation be
    /// valid (their loop would never end), the operator and k are redrawn.
    fn mutate_retry_each<R: Rng + ?Sized>(&self, rng: &mut R) -> Body {
        'draw: loop {
            let u = rng.random::<f64>();
            let k = rng.random_range(0..=3usize);
            let size = self.voxel_count();
            let op = if u < 1.0 / 3.0 {
                0
            } else if u < 2.0 / 3.0 {
                1
            } else {
                2
            };
            if (op == 0 && size + k > MAX_VOXELS) || (op == 2 && size < MIN_VOXELS + k) {
                continue;
            }
            let mut cells = self.cells;
            for _ in 0..k {
                match op {
                    0 => {
                        let f = frontier(&cells);
                        let cell = f[rng.random_range(0..f.len())];
                        cells[cell] = Voxel::FILLED[rng.random_range(0..4)];
                    }
                    1 => {
                        let mut pairs = Vec::new();
                        for cell in filled_cells(&cells) {
                            for v in Voxel::FILLED {
                                if v == cells[cell] {
                                    continue;
                                }
                                let mut t = cells;
                                t[cell] = v;
                                if validate(&t).is_ok() {
                                    pairs.push((cell, v));
                                }
                            }
                        }
                        if pairs.is_empty() {
                            continue 'draw;
                        }
                        let (cell, v) = pairs[rng.random_range(0..pairs.len())];
                        cells[cell] = v;
                    }
                    _ => {
                        let removable: Vec<usize> = filled_cells(&cells)
                            .into_iter()
                            .filter(|&cell| {
                                let mut t = cells;
                                t[cell] = Voxel::Empty;
                                validate(&t).is_ok()
                            })
                            .collect();
                        if removable.is_empty() {
                            continue 'draw;
                        }
                        cells[removable[rng.random_range(0..removable.len())]] = Voxel::Empty;
                    }
                }
            }
            debug_assert!(validate(&cells).is_ok());
            return Body { cells };
        }
    }
}

/// What body mutation does when a result would be invalid. The paper says only "we try
/// another mutation".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BodyMutation {
    /// Lamarck's reading: apply the whole mutation, then redraw operator and k if the result
    /// is invalid (so deletions from fragile bodies are often replaced by another operator).
    #[default]
    Redraw,
    /// The authors' code: redraw operator and k only at the size bounds; retry each single
    /// add, change or delete until it is valid.
    RetryEach,
}

fn filled_cells(cells: &[Voxel; CELLS]) -> Vec<usize> {
    (0..CELLS).filter(|&i| cells[i].is_filled()).collect()
}

/// Empty cells orthogonally adjacent to a filled one, in row-major order.
fn frontier(cells: &[Voxel; CELLS]) -> Vec<usize> {
    (0..CELLS)
        .filter(|&i| !cells[i].is_filled() && neighbours(i).any(|j| cells[j].is_filled()))
        .collect()
}

fn neighbours(i: usize) -> impl Iterator<Item = usize> {
    let (r, c) = ((i / GRID) as isize, (i % GRID) as isize);
    [(-1, 0), (1, 0), (0, -1), (0, 1)]
        .into_iter()
        .map(move |(dr, dc)| (r + dr, c + dc))
        .filter(|&(r, c)| r >= 0 && c >= 0 && r < GRID as isize && c < GRID as isize)
        .map(|(r, c)| r as usize * GRID + c as usize)
}

fn validate(cells: &[Voxel; CELLS]) -> Result<(), BodyError> {
    let filled = filled_cells(cells);
    if filled.len() < MIN_VOXELS || filled.len() > MAX_VOXELS {
        return Err(BodyError::Size {
            text: text_of(cells),
            count: filled.len(),
        });
    }
    let first = filled[0];
    let mut seen = [false; CELLS];
    let mut stack = vec![first];
    seen[first] = true;
    while let Some(i) = stack.pop() {
        for j in neighbours(i) {
            if cells[j].is_filled() && !seen[j] {
                seen[j] = true;
                stack.push(j);
            }
        }
    }
    if let Some(&cut) = filled.iter().find(|&&i| !seen[i]) {
        return Err(BodyError::Disconnected {
            text: text_of(cells),
            row: cut / GRID,
            col: cut % GRID,
            first_row: first / GRID,
            first_col: first % GRID,
        });
    }
    if !cells.iter().any(|v| v.is_actuator()) {
        return Err(BodyError::NoActuator {
            text: text_of(cells),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn ten_thousand_random_bodies_are_valid_and_sized_10_to_20() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..10_000 {
            let b = Body::random(&mut rng);
            assert!(validate(b.cells()).is_ok(), "{b}");
            assert!((10..=20).contains(&b.voxel_count()), "{b}");
        }
    }

    #[test]
    fn ten_thousand_mutation_chains_stay_valid() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut unchanged = 0;
        for _ in 0..10_000 {
            let mut b = Body::random(&mut rng);
            for _ in 0..10 {
                let m = b.mutate(&mut rng);
                assert!(validate(m.cells()).is_ok(), "{m}");
                if m == b {
                    unchanged += 1;
                }
                b = m;
            }
        }
        // k = 0 has probability 1/4, so about a quarter (plus no-op changes) stay equal; the
        // exact distribution is pinned by the next test.
        assert!(unchanged > 20_000 && unchanged < 40_000, "{unchanged}");
    }

    /// What a mutation did, as far as the result shows it: 0 unchanged; 1-3 `add` applied
    /// k = 1-3 times (k more voxels); 4-6 `delete` k times (k fewer); 7-9 `change`, leaving
    /// 1-3 cells different (a cell changed twice may differ once, or not at all: then it is
    /// bin 0). Adding and deleting always move the voxel count by exactly k (the frontier holds
    /// empty cells only, the deleted cells are filled ones), so the bins tell op and k apart.
    const BINS: usize = 10;

    fn bin(before: &Body, after: &Body) -> usize {
        let delta = after.voxel_count() as i64 - before.voxel_count() as i64;
        let differing = (0..CELLS)
            .filter(|&i| before.cells[i] != after.cells[i])
            .count();
        match delta {
            0 if differing == 0 => 0,
            0 => 6 + differing,
            d if d > 0 => d as usize,
            d => 3 + (-d) as usize,
        }
    }

    /// Filled cells, and empty cells orthogonally next to a filled one, written out again from
    /// SPEC §1 (not with the module's helpers) so the expectation is computed independently.
    fn filled_of(cells: &[Voxel; CELLS]) -> Vec<usize> {
        (0..CELLS).filter(|&i| cells[i] != Voxel::Empty).collect()
    }

    /// Adds to `out[bin]` the probability of every path of `k` deletions (each a uniform filled
    /// cell) or `k` changes (a uniform filled cell to a uniform other type) from `cells` that
    /// ends in a valid body.
    fn enumerate(
        start: &[Voxel; CELLS],
        cells: [Voxel; CELLS],
        delete: bool,
        k: usize,
        p: f64,
        out: &mut [f64; BINS],
    ) {
        if k == 0 {
            if validate(&cells).is_ok() {
                let (a, b) = (Body { cells: *start }, Body { cells });
                out[bin(&a, &b)] += p;
            }
            return;
        }
        let filled = filled_of(&cells);
        for &cell in &filled {
            if delete {
                let mut next = cells;
                next[cell] = Voxel::Empty;
                enumerate(start, next, delete, k - 1, p / filled.len() as f64, out);
            } else {
                for v in Voxel::FILLED.into_iter().filter(|&v| v != cells[cell]) {
                    let mut next = cells;
                    next[cell] = v;
                    enumerate(
                        start,
                        next,
                        delete,
                        k - 1,
                        p / (3 * filled.len()) as f64,
                        out,
                    );
                }
            }
        }
    }

    /// The exact distribution of `bin(body, body.mutate())`: op ~ U{add, change, delete} and
    /// k ~ U{0..3} (12 equally likely pairs), each pair's paths weighted by their probability
    /// and kept only when the result is valid, then renormalised (the retry loop). Adding k
    /// voxels on the frontier keeps the body connected and its actuators, so it is valid
    /// exactly when the grid has room for k more (when it fills up, the frontier is empty and
    /// the attempt is rejected).
    fn expected_bins(body: &Body) -> [f64; BINS] {
        let mut w = [0.0; BINS];
        for _op in 0..3 {
            w[0] += 1.0 / 12.0; // k = 0: the body itself, valid
        }
        for k in 1..=3 {
            if body.voxel_count() + k <= CELLS {
                w[k] += 1.0 / 12.0;
            }
            enumerate(&body.cells, body.cells, true, k, 1.0 / 12.0, &mut w);
            enumerate(&body.cells, body.cells, false, k, 1.0 / 12.0, &mut w);
        }
        let total: f64 = w.iter().sum();
        w.map(|x| x / total)
    }

    /// Upper 1e-6 quantiles of the chi-square distribution with 1 to 9 degrees of freedom.
    const CHI2_1E6: [f64; 9] = [
        23.93, 27.63, 30.66, 33.38, 35.89, 38.26, 40.52, 42.70, 44.81,
    ];

    #[test]
    fn operator_and_count_frequencies_match_the_exact_distribution_after_rejection() {
        // A mid-size body; the smallest valid body (every deletion rejected, a change often
        // removes its one actuator); a nearly full grid (no room to add 2 or 3); and a snake
        // whose middle voxels are cut vertices (deletions often disconnect it).
        let bodies = [
            "00300/01330/11111/01010/01010",
            "30000/10000/11000/01000/00000",
            "11111/11111/11311/11111/11110",
            "33333/00001/11111/10000/11111",
        ];
        let n = 40_000;
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for text in bodies {
            let body = Body::parse(text).unwrap();
            let p = expected_bins(&body);
            let mut observed = [0usize; BINS];
            for _ in 0..n {
                observed[bin(&body, &body.mutate(&mut rng))] += 1;
            }
            // Chi-square over the bins that can occur; the threshold is the 1e-6 quantile, so
            // a correct implementation fails with probability 1e-6 per body (seeds are fixed:
            // deterministic anyway). Impossible bins must stay empty.
            let mut chi2 = 0.0;
            let mut used = 0;
            for b in 0..BINS {
                let e = p[b] * n as f64;
                if p[b] == 0.0 {
                    assert_eq!(observed[b], 0, "{text}: bin {b} is impossible");
                    continue;
                }
                assert!(e >= 5.0, "{text}: bin {b} expects {e:.1}: too few samples");
                chi2 += (observed[b] as f64 - e).powi(2) / e;
                used += 1;
            }
            let limit = CHI2_1E6[used - 2];
            println!(
                "{text}: chi2 {chi2:.2} on {} dof (limit {limit}); observed {observed:?}, \
                 expected {:?}",
                used - 1,
                p.map(|x| (x * n as f64).round())
            );
            assert!(
                chi2 < limit,
                "{text}: observed {observed:?}, expected {:?}: chi2 {chi2:.1} >= {limit}",
                p.map(|x| x * n as f64)
            );
        }
    }

    #[test]
    fn text_form_round_trips() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..1000 {
            let b = Body::random(&mut rng);
            assert_eq!(Body::parse(&b.to_string()).unwrap(), b);
        }
        let t = "00300/01330/11111/01010/01010";
        assert_eq!(Body::parse(t).unwrap().to_string(), t);
    }

    #[test]
    fn malformed_text_names_the_problem() {
        let e = Body::parse("00300/01330/11111/01010").unwrap_err();
        assert!(matches!(e, BodyError::RowCount { rows: 4, .. }), "{e}");
        let e = Body::parse("00300/0133/11111/01010/01010").unwrap_err();
        assert!(
            matches!(e, BodyError::RowLength { row: 1, len: 4, .. }),
            "{e}"
        );
        let e = Body::parse("00300/01730/11111/01010/01010").unwrap_err();
        assert!(
            matches!(
                e,
                BodyError::BadCell {
                    row: 1,
                    col: 2,
                    found: '7',
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("row 1, column 2"), "{e}");
        let e = Body::parse("33000/00000/00000/00000/00333").unwrap_err();
        assert!(matches!(e, BodyError::Disconnected { .. }), "{e}");
        let e = Body::parse("11100/11100/00000/00000/00000").unwrap_err();
        assert!(matches!(e, BodyError::NoActuator { .. }), "{e}");
        let e = Body::parse("31100/10000/00000/00000/00000").unwrap_err();
        assert!(matches!(e, BodyError::Size { count: 4, .. }), "{e}");
        assert!(e.to_string().contains("4 voxels"), "{e}");
    }

    #[test]
    fn mirror_is_an_involution_and_keeps_validity() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..1000 {
            let b = Body::random(&mut rng);
            let m = b.mirror();
            assert!(validate(m.cells()).is_ok());
            assert_eq!(m.mirror(), b);
        }
        let b = Body::parse("30000/30000/31000/11000/11000").unwrap();
        assert_eq!(b.mirror().to_string(), "00003/00003/00013/00011/00011");
    }

    #[test]
    fn actuators_are_row_major() {
        let b = Body::parse("00300/01340/11111/04010/01010").unwrap();
        assert_eq!(b.actuators(), vec![(0, 2), (1, 2), (1, 3), (3, 1)]);
    }
}
