//! Model version 3's contacts (docs/model.md, section 14): which feet carry the body in each tenth
//! of a move, from where every foot's wires have carried it by the middle of that tenth, in exact
//! integer geometry; and the move's score from them (version 4: weighted by the feet's elastic
//! shares, section 15; version 5: with the footprints where the strokes have carried them,
//! section 16).
//!
//! The body is rigid and rests on the highest plane under its feet at the centre of gravity (the
//! "transit plane"): a lifting or lowering foot is part way up, so it carries while it is the
//! lowest. The supporting planes that are highest at the centre are the planes of the lower convex
//! hull of the feet over the centre, so the candidates are the planes through three feet whose
//! footprint triangle contains the centre and that no foot lies below (the floor under the belly,
//! the level plane of height 0, never changes the result). Every test is the sign of an integer
//! combination of heights, in 64 bits over a common denominator or in 128 bits with the
//! denominators multiplied out, so ties are ties.

use std::sync::{OnceLock, RwLock};

use rustc_hash::FxHashMap;

use super::automaton::Axis;
use crate::body::{BodyPlan, MAX_LEGS};
use crate::capabilities::QUANTA_PER_UNIT;

/// Parts of a move: feet are placed at each part's middle and travel in each part.
pub const TENTHS: usize = 10;

/// Largest number of vertical combinations (every leg's height before the move and its vertical
/// command) whose carrying sets are computed when the model is built; beyond it they are computed
/// move by move, to the same result.
pub const MAX_TABLED_COMBINATIONS: usize = 1 << 16;

/// A foot height in quanta as an exact fraction (`den > 0`).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) struct Height {
    num: i64,
    den: i64,
}

/// A triangle of feet whose footprint contains the centre of gravity (corners positively
/// oriented), and its corners' footprints.
#[derive(Copy, Clone, Debug)]
struct Triangle {
    corners: [usize; 3],
    points: [(i64, i64); 3],
}

impl Triangle {
    /// Foot `k`'s weights against this triangle's plane: `(A, A_a, A_b, A_c)` with `A` twice the
    /// triangle's area (positive) and `A_a` twice the signed area of the triangle with corner `a`
    /// replaced by `k`, so the plane's height under `k` is `(A_a z_a + A_b z_b + A_c z_c) / A`.
    fn weights(&self, foot: (i64, i64)) -> [i64; 4] {
        let [a, b, c] = self.points;
        plane_weights(a, b, c, foot)
    }
}

/// Version 5's body (docs/model.md, section 16): a half body-unit along the body, in u, as
/// (numerator, denominator): half the distance between two leg pairs.
pub(crate) const fn half_unit_along(plan: BodyPlan) -> (i64, i64) {
    match plan {
        BodyPlan::Six => (100, 3),
        BodyPlan::Eight => (175, 6),
    }
}

/// Version 5: how far ahead of its nominal position a foot sits when it is all the way forward
/// (`back = 0`), in quanta: half the default stroke, so the stroke is centred on the segment.
pub(crate) const RELAXED_AHEAD_QUANTA: i64 = 10 * QUANTA_PER_UNIT;

/// Twice the signed area of the triangle `p q r`.
fn area2(p: (i64, i64), q: (i64, i64), r: (i64, i64)) -> i64 {
    (q.0 - p.0) * (r.1 - p.1) - (q.1 - p.1) * (r.0 - p.0)
}

/// The plane weights of a point against the (positively oriented) triangle `a b c`.
fn plane_weights(a: (i64, i64), b: (i64, i64), c: (i64, i64), point: (i64, i64)) -> [i64; 4] {
    [
        area2(a, b, c),
        area2(point, b, c),
        area2(a, point, c),
        area2(a, b, point),
    ]
}

/// The triangles of a body plan that can carry the body.
#[derive(Clone, Debug)]
pub(crate) struct Geometry {
    legs: usize,
    feet: [(i64, i64); MAX_LEGS],
    triangles: Vec<Triangle>,
    /// A bound on every plane weight's magnitude (twice a triangle's area): `8 max|x| max|y|`.
    largest_weight: i128,
}

impl Geometry {
    pub(crate) fn of(plan: BodyPlan) -> Geometry {
        let feet: Vec<(i64, i64)> = (0..plan.legs())
            .map(|leg| plan.foot_half_units(leg))
            .collect();
        Geometry::at(&feet)
    }

    /// The carrying triangles of feet standing at these footprints (any integer scale: only the
    /// footprints' positions against the centre of gravity, the origin, matter).
    pub(crate) fn at(feet: &[(i64, i64)]) -> Geometry {
        let legs = feet.len();
        let centre = (0, 0);
        let mut triangles = Vec::with_capacity(16);
        for a in 0..legs {
            for b in a + 1..legs {
                for c in b + 1..legs {
                    let (mut pa, mut pb, pc) = (feet[a], feet[b], feet[c]);
                    let mut corners = [a, b, c];
                    let mut area = area2(pa, pb, pc);
                    if area == 0 {
                        continue;
                    }
                    if area < 0 {
                        (pa, pb) = (pb, pa);
                        corners.swap(0, 1);
                        area = -area;
                    }
                    let inside = [area2(centre, pb, pc), area2(pa, centre, pc)];
                    let third = area - inside[0] - inside[1];
                    if inside[0] < 0 || inside[1] < 0 || third < 0 {
                        continue;
                    }
                    triangles.push(Triangle {
                        corners,
                        points: [pa, pb, pc],
                    });
                }
            }
        }
        let mut at = [(0, 0); MAX_LEGS];
        at[..legs].copy_from_slice(feet);
        let largest = |of: fn(&(i64, i64)) -> i64| feet.iter().map(of).max().unwrap_or(0) as i128;
        Geometry {
            legs,
            feet: at,
            triangles,
            largest_weight: 8 * largest(|f| f.0.abs()) * largest(|f| f.1.abs()),
        }
    }

    /// Sign of `A z_k - (A_a z_a + A_b z_b + A_c z_c)`: the height of `z_k` above the plane, times
    /// `A` and every denominator involved.
    fn above(weights: &[i64; 4], corners: [Height; 3], point: Height) -> std::cmp::Ordering {
        let [a, b, c] = corners;
        let scale_of = |skip: usize| -> i128 {
            [point, a, b, c]
                .iter()
                .enumerate()
                .filter(|&(i, _)| i != skip)
                .map(|(_, h)| h.den as i128)
                .product()
        };
        let total = weights[0] as i128 * point.num as i128 * scale_of(0)
            - weights[1] as i128 * a.num as i128 * scale_of(1)
            - weights[2] as i128 * b.num as i128 * scale_of(2)
            - weights[3] as i128 * c.num as i128 * scale_of(3);
        total.cmp(&0)
    }

    /// The feet that carry the body with its feet at these heights: those common to every highest
    /// supporting plane (docs/model.md, section 14); 0 when no foot is common to all of them.
    pub(crate) fn carrying(&self, heights: &[Height]) -> u8 {
        debug_assert_eq!(heights.len(), self.legs);
        // Over a common denominator every test is a few 128-bit products (heights are at most
        // 10^6 quanta over a denominator of at most 2^24, the weights those of the footprints);
        // the general path multiplies the denominators out.
        let common = heights.iter().try_fold(1i64, |lcm, h| {
            let lcm = lcm / gcd(lcm, h.den) * h.den;
            (lcm <= 1 << 24).then_some(lcm)
        });
        if let Some(common) = common {
            let mut scaled = [Height { num: 0, den: 1 }; MAX_LEGS];
            for (leg, h) in heights.iter().enumerate() {
                scaled[leg] = Height {
                    num: h.num * (common / h.den),
                    den: 1,
                };
            }
            let largest_height = scaled.iter().map(|h| h.num.abs()).max().unwrap_or(0) as i128;
            if 4 * self.largest_weight * largest_height < i64::MAX as i128 {
                // Four products that cannot overflow 64 bits.
                return self.carrying_with(&scaled[..self.legs], |weights, corners, point| {
                    let [a, b, c] = corners;
                    (weights[0] * point.num
                        - weights[1] * a.num
                        - weights[2] * b.num
                        - weights[3] * c.num)
                        .cmp(&0)
                });
            }
            return self.carrying_with(&scaled[..self.legs], |weights, corners, point| {
                let [a, b, c] = corners;
                let w = weights.map(|w| w as i128);
                (w[0] * point.num as i128
                    - w[1] * a.num as i128
                    - w[2] * b.num as i128
                    - w[3] * c.num as i128)
                    .cmp(&0)
            });
        }
        self.carrying_with(heights, Geometry::above)
    }

    fn carrying_with(
        &self,
        heights: &[Height],
        above: impl Fn(&[i64; 4], [Height; 3], Height) -> std::cmp::Ordering,
    ) -> u8 {
        let mut carrying = u8::MAX;
        let mut found = false;
        for triangle in &self.triangles {
            let corners = triangle.corners.map(|leg| heights[leg]);
            let mut tight = 0u8;
            let supporting = heights.iter().enumerate().all(|(leg, &height)| {
                match above(&triangle.weights(self.feet[leg]), corners, height) {
                    std::cmp::Ordering::Less => false,
                    std::cmp::Ordering::Equal => {
                        tight |= 1 << leg;
                        true
                    }
                    std::cmp::Ordering::Greater => true,
                }
            });
            if !supporting {
                continue;
            }
            carrying &= tight;
            found = true;
        }
        debug_assert!(
            found,
            "the centre of gravity lies within the feet's footprint"
        );
        // The floor under the belly (the level plane of height 0) needs no test of its own: when
        // it is as high as the planes over the centre, the feet common to those are on it too
        // (the literal definition in the tests includes it, to the same result).
        if found { carrying } else { 0 }
    }
}

/// Version 4's load shares of one carrying set (docs/model.md, section 15): foot `j` carries
/// `shares[j] / den` of the body's weight (0 for a foot outside the set).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) struct Loads {
    shares: [i128; MAX_LEGS],
    den: i128,
}

impl Loads {
    /// Foot `leg`'s share of the weight, as (numerator, denominator).
    #[cfg(test)]
    pub(crate) fn share(&self, leg: usize) -> (i128, i128) {
        (self.shares[leg], self.den)
    }

    /// `sum_j shares_j^2 / den^2`, the elastic energy up to a constant, as a fraction (for the
    /// nominal footprints, whose shares are small: version 5 does not compare energies).
    fn energy(&self) -> (i128, i128) {
        let squares = self.shares.iter().map(|&s| s * s).sum();
        (squares, self.den * self.den)
    }
}

/// The balance constraints' least-norm solution on exactly the feet of `subset`: the shares
/// that hold the centre (sum 1, no moment about the origin) with the least sum of squares, not
/// yet required to be non-negative, and the multipliers that give them (`shares_j = m . (1, x_j,
/// y_j) / den` for every foot `j`, in or out of the subset). `None` when the subset's footprints
/// are collinear.
struct Balance {
    /// `den` times the multipliers.
    multipliers: [i128; 3],
    den: i128,
}

impl Balance {
    fn of(feet: &[(i64, i64)], subset: u16) -> Option<Balance> {
        let members = (0..feet.len()).filter(|&j| subset >> j & 1 == 1);
        // Rows of the balance constraints over the subset: 1 (weight), x and y (moments).
        let row = |r: usize, j: usize| -> i128 {
            match r {
                0 => 1,
                1 => feet[j].0 as i128,
                _ => feet[j].1 as i128,
            }
        };
        let mut gram = [[0i128; 3]; 3];
        for j in members {
            for (r, gram_row) in gram.iter_mut().enumerate() {
                for (c, entry) in gram_row.iter_mut().enumerate() {
                    *entry += row(r, j) * row(c, j);
                }
            }
        }
        let cofactor = |r: usize, c: usize| {
            let (r0, r1) = ([1, 0, 0][r], [2, 2, 1][r]);
            let (c0, c1) = ([1, 0, 0][c], [2, 2, 1][c]);
            let minor = gram[r0][c0] * gram[r1][c1] - gram[r0][c1] * gram[r1][c0];
            if (r + c).is_multiple_of(2) {
                minor
            } else {
                -minor
            }
        };
        let det: i128 = (0..3).map(|c| gram[0][c] * cofactor(0, c)).sum();
        if det == 0 {
            return None;
        }
        // The least-norm solution lies in the constraints' row space: shares = rows^T m with
        // gram m = (1, 0, 0), so m is the first column of the adjugate over the determinant.
        let sign = det.signum();
        Some(Balance {
            multipliers: [0, 1, 2].map(|c| sign * cofactor(0, c)),
            den: det.abs(),
        })
    }

    /// `den` times foot `j`'s share (or, outside the subset, its multiplier).
    fn at(&self, foot: (i64, i64)) -> i128 {
        self.multipliers[0]
            + self.multipliers[1] * foot.0 as i128
            + self.multipliers[2] * foot.1 as i128
    }
}

/// The shares of the feet of `subset` alone, if they hold the centre and are all non-negative;
/// `None` when that set of feet cannot hold it.
fn least_norm_shares(feet: &[(i64, i64)], subset: u16) -> Option<Loads> {
    let members: Vec<usize> = (0..feet.len()).filter(|&j| subset >> j & 1 == 1).collect();
    let mut shares = [0i128; MAX_LEGS];
    let den = match Balance::of(feet, subset) {
        Some(balance) => {
            for &j in &members {
                shares[j] = balance.at(feet[j]);
            }
            balance.den
        }
        None => {
            // Every foot sits at x = +-c (docs/model.md sections 1 and 16), so a set whose
            // footprints are collinear is one side's feet, which cannot hold the centre, or a
            // pair, which holds it only when it is symmetric about it, half each.
            let [a, b] = members[..] else { return None };
            if feet[a].0 + feet[b].0 != 0 || feet[a].1 + feet[b].1 != 0 {
                return None;
            }
            shares[a] = 1;
            shares[b] = 1;
            2
        }
    };
    if members.iter().any(|&j| shares[j] < 0) {
        return None;
    }
    Some(reduced(shares, den))
}

/// The shares over their greatest common divisor with the denominator.
fn reduced(mut shares: [i128; MAX_LEGS], den: i128) -> Loads {
    let common = shares.iter().fold(den, |g, &s| gcd128(g, s));
    for share in &mut shares {
        *share /= common;
    }
    Loads {
        shares,
        den: den / common,
    }
}

/// Version 5's load shares of the carrying feet `carrying` at these footprints: the same
/// elastic solution as version 4's, found without comparing energies (their squares outgrow 128
/// bits at these scales) by its optimality conditions: the subset whose balanced least-norm
/// shares are all non-negative and whose multipliers give no other carrying foot a positive
/// share. The objective is strictly convex, so that solution is the only one. A symmetric pair
/// (the centre on a knife edge) carries half each. `None` when no shares hold the centre.
pub(crate) fn elastic_shares_at(feet: &[(i64, i64)], carrying: u8) -> Option<Loads> {
    let carrying = carrying as u16;
    let mut subset = carrying;
    while subset != 0 {
        if let Some(balance) = Balance::of(feet, subset) {
            let mut shares = [0i128; MAX_LEGS];
            let optimal = (0..feet.len())
                .filter(|&j| carrying >> j & 1 == 1)
                .all(|j| {
                    let value = balance.at(feet[j]);
                    if subset >> j & 1 == 1 {
                        shares[j] = value;
                        value >= 0
                    } else {
                        value <= 0
                    }
                });
            if optimal {
                // Not reduced: a tenth's score rounds the same fraction either way.
                return Some(Loads {
                    shares,
                    den: balance.den,
                });
            }
        }
        subset = (subset - 1) & carrying;
    }
    // No three feet of the set span the plane: a pair, holding the centre when symmetric about
    // it (docs/model.md section 15's rule, which version 4's table applies too).
    least_norm_shares(feet, carrying)
}

/// Version 4's load shares of every set of feet, by leg mask: the non-negative shares that hold
/// the centre of gravity with the least sum of squares (every foot an equal spring: the elastic
/// solution), or `None` for a set that cannot hold it.
pub(crate) fn elastic_loads(plan: BodyPlan) -> Vec<Option<Loads>> {
    let feet: Vec<(i64, i64)> = (0..plan.legs())
        .map(|leg| plan.foot_half_units(leg))
        .collect();
    let sets = 1usize << plan.legs();
    let holding: Vec<Option<Loads>> = (0..sets)
        .map(|subset| least_norm_shares(&feet, subset as u16))
        .collect();
    (0..sets)
        .map(|mask| {
            let mut best: Option<Loads> = None;
            // Every subset of the mask, the mask itself included.
            let mut subset = mask;
            while subset != 0 {
                if let Some(candidate) = holding[subset] {
                    let lower = best.is_none_or(|b| {
                        let (cn, cd) = candidate.energy();
                        let (bn, bd) = b.energy();
                        cn * bd < bn * cd
                    });
                    if lower {
                        best = Some(candidate);
                    }
                }
                subset = (subset - 1) & mask;
            }
            best
        })
        .collect()
}

/// `numerator / den` rounded to the nearest integer, halves away from zero (`den > 0`).
pub(super) fn round_half_away(numerator: i128, den: i128) -> i64 {
    let magnitude = (2 * numerator.abs() + den) / (2 * den);
    (numerator.signum() * magnitude) as i64
}

fn gcd128(a: i128, b: i128) -> i128 {
    let (mut a, mut b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

fn gcd(a: i64, b: i64) -> i64 {
    let (mut a, mut b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// `position` moved at most `reach` towards `target`.
fn toward(position: i64, target: i64, reach: i64) -> i64 {
    if target >= position {
        target.min(position + reach)
    } else {
        target.max(position - reach)
    }
}

/// One leg's vertical transitions in tenths: per (vertical position index, command), its height
/// at the middle of each tenth.
pub(crate) fn leg_heights(
    axis: &Axis,
    vertical_rate_quanta: i64,
    lift_time_milli: i64,
) -> Vec<[Height; TENTHS]> {
    let mut heights = Vec::with_capacity(axis.len() * 2);
    for (index, &up) in axis.positions.iter().enumerate() {
        for command in 0..2 {
            let new_up = axis.positions[axis.next[index][command] as usize];
            heights.push(std::array::from_fn(|tenth| {
                if lift_time_milli <= 0 {
                    return Height {
                        num: new_up,
                        den: 1,
                    };
                }
                // Speed vertical_rate / min(1, lift_time) per move, at the tenth's middle
                // (2 tenth + 1) / 20 of a move: over the denominator 20 min(1000, lift_time).
                let den = 20 * lift_time_milli.min(1000);
                let reach = vertical_rate_quanta * 1000 * (2 * tenth as i64 + 1);
                Height {
                    num: toward(up * den, new_up * den, reach),
                    den,
                }
            }));
        }
    }
    heights
}

/// One leg's horizontal transitions in tenths: per (horizontal position index, command), the
/// foot's backward travel in each tenth, in tenths of a quantum (it travels at its rate from the
/// start of the move until it arrives).
pub(crate) fn leg_travel(axis: &Axis, horizontal_rate_quanta: i64) -> Vec<[i32; TENTHS]> {
    let mut travel = Vec::with_capacity(axis.len() * 2);
    for (index, &back) in axis.positions.iter().enumerate() {
        for command in 0..2 {
            let new_back = axis.positions[axis.next[index][command] as usize];
            let at =
                |tenths: i64| toward(10 * back, 10 * new_back, horizontal_rate_quanta * tenths);
            travel.push(std::array::from_fn(|tenth| {
                (at(tenth as i64 + 1) - at(tenth as i64)) as i32
            }));
        }
    }
    travel
}

/// One leg's backward position at the middle of each tenth, per (horizontal position index,
/// command), in twentieths of a quantum: where version 5 places its footprint.
pub(crate) fn leg_back_middles(axis: &Axis, horizontal_rate_quanta: i64) -> Vec<[i64; TENTHS]> {
    let mut middles = Vec::with_capacity(axis.len() * 2);
    for (index, &back) in axis.positions.iter().enumerate() {
        for command in 0..2 {
            let new_back = axis.positions[axis.next[index][command] as usize];
            middles.push(std::array::from_fn(|tenth| {
                toward(
                    20 * back,
                    20 * new_back,
                    horizontal_rate_quanta * (2 * tenth as i64 + 1),
                )
            }));
        }
    }
    middles
}

/// How the carrying feet share the body's weight: versions 3, 4 and 5.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) enum Carriers {
    /// Version 3: the body moves with the carrying feet's plain mean travel.
    Mean,
    /// Version 4: each carrying foot weighted by its elastic share, at the nominal footprints.
    Elastic,
    /// Version 5: the footprints where the strokes have carried them, for the carrying feet and
    /// for their elastic shares.
    Moving,
}

/// Largest number of moves whose tenths version 5 keeps (about 320 bytes each); the cache is
/// emptied when it is full, which changes no score (each is a function of the model's tables).
pub const MAX_CACHED_MOVES: usize = 1 << 15;

/// Version 5's footprints, and the tenths of the moves scored so far.
#[derive(Debug)]
struct Moving {
    /// Per leg, by `horizontal index * 2 + command`: the foot's backward position at the middle
    /// of each tenth (twentieths of a quantum).
    backs: Vec<Vec<[i64; TENTHS]>>,
    /// Per leg, the stride of its digit (`horizontal index * 2 + command`) in a move's index.
    stride: [usize; MAX_LEGS],
    /// Per leg: the footprint's x (+-1: the sides' half-width, a scale that changes nothing) and
    /// its y at `back = RELAXED_AHEAD_QUANTA`, the nominal place, over the common scale.
    nominal: [(i64, i64); MAX_LEGS],
    /// `20 x den` of the half body-unit along the body: y's scale per quantum of back.
    per_quantum: i64,
    cache: RwLock<FxHashMap<(usize, usize), [TenthScore; TENTHS]>>,
}

impl Clone for Moving {
    fn clone(&self) -> Moving {
        Moving {
            backs: self.backs.clone(),
            stride: self.stride,
            nominal: self.nominal,
            per_quantum: self.per_quantum,
            cache: RwLock::new(FxHashMap::default()),
        }
    }
}

/// The stride of each leg's digit in a mixed-radix index whose digit `leg` counts
/// `radices[leg]` values, lowest leg first, and the number of indices; saturating, as the
/// products only size tables and caches that are refused or bounded when too large.
fn digit_strides(radices: impl Iterator<Item = usize>) -> ([usize; MAX_LEGS], usize) {
    let mut stride = [0usize; MAX_LEGS];
    let mut product = 1usize;
    for (leg, radix) in radices.enumerate() {
        stride[leg] = product;
        product = product.saturating_mul(radix);
    }
    (stride, product)
}

impl Moving {
    fn build(plan: BodyPlan, horizontal: &[Axis], rates: &[(i64, i64, i64)]) -> Moving {
        let legs = plan.legs();
        let backs: Vec<_> = (0..legs)
            .map(|leg| leg_back_middles(&horizontal[leg], rates[leg].1))
            .collect();
        let (stride, _) = digit_strides(backs.iter().map(Vec::len));
        // y in u = y_half x num / den + (RELAXED_AHEAD - back); over 20 000 den (twentieths of a
        // quantum, the backs' unit) every footprint is a whole number.
        let (num, den) = half_unit_along(plan);
        let per_unit = 20 * QUANTA_PER_UNIT;
        let nominal = std::array::from_fn(|leg| {
            if leg >= legs {
                return (0, 0);
            }
            let (x, y) = plan.foot_half_units(leg);
            (
                x.signum(),
                y * num * per_unit + den * 20 * RELAXED_AHEAD_QUANTA,
            )
        });
        Moving {
            backs,
            stride,
            nominal,
            per_quantum: den,
            cache: RwLock::new(FxHashMap::default()),
        }
    }

    /// The footprints of every foot in one tenth of a move.
    fn footprints(&self, digits: &[usize; MAX_LEGS], tenth: usize) -> [(i64, i64); MAX_LEGS] {
        std::array::from_fn(|leg| {
            let (x, y) = self.nominal[leg];
            match self.backs.get(leg) {
                Some(backs) => (x, y - self.per_quantum * backs[digits[leg]][tenth]),
                None => (x, y),
            }
        })
    }
}

/// Everything version 3 needs to score a move, built once per model.
#[derive(Clone, Debug)]
pub(crate) struct Transit {
    legs: usize,
    /// Per leg, by `vertical index * 2 + command`.
    heights: Vec<Vec<[Height; TENTHS]>>,
    /// Per leg, by `horizontal index * 2 + command`.
    travel: Vec<Vec<[i32; TENTHS]>>,
    /// Per leg, the stride of its digit (`vertical index * 2 + command`) in a combination's index.
    stride: [usize; MAX_LEGS],
    /// Carrying sets per combination and tenth, each computed when a move first needs it, when
    /// there are at most [`MAX_TABLED_COMBINATIONS`] combinations (the values are a function of
    /// the rest of the tables, so when they are computed changes nothing).
    table: Option<Vec<OnceLock<[u8; TENTHS]>>>,
    /// Only for combinations beyond the table.
    geometry: Geometry,
    /// Ticks per tenth of a quantum of summed travel, by the number of carrying feet.
    forward_per_tenth_quantum: [i64; MAX_LEGS + 1],
    /// Turning-deduction ticks per tenth of a quantum of one side's summed travel, by the number
    /// of that side's carrying feet.
    side_per_tenth_quantum: [i64; MAX_LEGS + 1],
    /// Version 4: the elastic load shares of every carrying set (by leg mask); the body moves
    /// with its feet's load-weighted travel instead of their plain mean.
    loads: Option<Vec<Option<Loads>>>,
    /// Version 5: footprints that move with the feet (then `table` and `loads` are unused).
    moving: Option<Moving>,
}

/// Two transit tables score alike when their heights, travel and weights are equal: the geometry
/// follows from the body plan and the carrying sets from all of these.
impl PartialEq for Transit {
    fn eq(&self, other: &Transit) -> bool {
        self.legs == other.legs
            && self.heights == other.heights
            && self.travel == other.travel
            && self.forward_per_tenth_quantum == other.forward_per_tenth_quantum
            && self.side_per_tenth_quantum == other.side_per_tenth_quantum
            && self.loads.is_some() == other.loads.is_some()
            && self.moving.is_some() == other.moving.is_some()
    }
}

/// Ticks per tenth of a quantum: the model's 840 000 per quantum over ten.
const TICKS_PER_TENTH_QUANTUM: i64 = super::TICKS_PER_QUANTUM / TENTHS as i64;

/// One tenth's part of a move's score, and its turning push in tenths of a quantum over
/// `840` (exact: the side means' difference times 840).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct TenthScore {
    pub forward_ticks: i64,
    pub turning_ticks: i64,
    pub turn_840: i64,
    /// Version 5's turning push instead: `2 sum_j side_j w_j t_k,j` (side +1 right, -1 left; the
    /// load-weighted yaw push of the carrying feet) in tenths of a quantum, as (numerator,
    /// denominator); `(0, 0)` in the other versions.
    pub weighted_turn: (i128, i128),
    /// That push in whole ticks, rounded half away from zero (version 6 sums it: docs/model.md
    /// section 17); 0 in versions 3 and 4.
    pub turn_ticks: i64,
    pub carrying: u8,
}

impl Transit {
    pub(crate) fn build(
        plan: BodyPlan,
        vertical: &[Axis],
        horizontal: &[Axis],
        rates: &[(i64, i64, i64)],
        turning_permille: i64,
        carriers: Carriers,
    ) -> Transit {
        let legs = plan.legs();
        let heights: Vec<_> = (0..legs)
            .map(|leg| leg_heights(&vertical[leg], rates[leg].0, rates[leg].2))
            .collect();
        let travel: Vec<_> = (0..legs)
            .map(|leg| leg_travel(&horizontal[leg], rates[leg].1))
            .collect();
        let (stride, combinations) = digit_strides(heights.iter().map(Vec::len));
        let geometry = Geometry::of(plan);
        let mut forward_per_tenth_quantum = [0i64; MAX_LEGS + 1];
        let mut side_per_tenth_quantum = [0i64; MAX_LEGS + 1];
        for count in 1..=MAX_LEGS {
            forward_per_tenth_quantum[count] = TICKS_PER_TENTH_QUANTUM / count as i64;
            // 0.001 x permille of a side mean: 84 x permille / count ticks per tenth-quantum,
            // whole for every side of up to four feet.
            side_per_tenth_quantum[count] = if count <= MAX_LEGS / 2 {
                turning_permille * (TICKS_PER_TENTH_QUANTUM / 1000) / count as i64
            } else {
                0
            };
        }
        let moving = (carriers == Carriers::Moving).then(|| Moving::build(plan, horizontal, rates));
        let table = (combinations <= MAX_TABLED_COMBINATIONS && moving.is_none())
            .then(|| (0..combinations).map(|_| OnceLock::new()).collect());
        Transit {
            legs,
            heights,
            travel,
            stride,
            table,
            geometry,
            forward_per_tenth_quantum,
            side_per_tenth_quantum,
            loads: (carriers == Carriers::Elastic).then(|| elastic_loads(plan)),
            moving,
        }
    }

    /// Whether the footprints move with the feet (version 5).
    #[inline(always)]
    pub(crate) fn is_moving(&self) -> bool {
        self.moving.is_some()
    }

    /// Version 5: the index of a leg's horizontal digit in a move's index.
    #[inline(always)]
    pub(crate) fn horizontal(&self, leg: usize, horizontal_index: usize, command: usize) -> usize {
        self.moving.as_ref().map_or(0, |moving| {
            (horizontal_index * 2 + command) * moving.stride[leg]
        })
    }

    /// Version 5: every tenth of a move, from its vertical `combination`, its `horizontal` index
    /// and every leg's travel (a function of the two indices, passed in to save the lookup).
    pub(crate) fn moving_tenths(
        &self,
        combination: usize,
        horizontal: usize,
        travel: &[[i32; TENTHS]; MAX_LEGS],
    ) -> [TenthScore; TENTHS] {
        let moving = self.moving.as_ref().expect("version 5's footprints");
        let key = (combination, horizontal);
        if let Some(tenths) = moving.cache.read().expect("cache lock").get(&key) {
            return *tenths;
        }
        let mut vertical_digits = [0usize; MAX_LEGS];
        let mut horizontal_digits = [0usize; MAX_LEGS];
        for leg in 0..self.legs {
            vertical_digits[leg] = combination / self.stride[leg] % self.heights[leg].len();
            horizontal_digits[leg] = horizontal / moving.stride[leg] % moving.backs[leg].len();
        }
        let tenths = std::array::from_fn(|tenth| {
            let heights: [Height; MAX_LEGS] = std::array::from_fn(|leg| {
                if leg < self.legs {
                    self.heights[leg][vertical_digits[leg]][tenth]
                } else {
                    Height { num: 0, den: 1 }
                }
            });
            let feet = moving.footprints(&horizontal_digits, tenth);
            let (heights, feet) = (&heights[..self.legs], &feet[..self.legs]);
            let carrying = Geometry::at(feet).carrying(heights);
            let loads = elastic_shares_at(feet, carrying);
            let per_leg: [i32; MAX_LEGS] = std::array::from_fn(|leg| travel[leg][tenth]);
            self.score_tenth(carrying, &per_leg, loads.as_ref())
        });
        let mut cache = moving.cache.write().expect("cache lock");
        if cache.len() >= MAX_CACHED_MOVES {
            cache.clear();
        }
        cache.insert(key, tenths);
        tenths
    }

    /// The carrying sets of every tenth for one combination, from the geometry.
    fn compute_carrying(&self, combination: usize) -> [u8; TENTHS] {
        let mut digits = [0usize; MAX_LEGS];
        for (leg, digit) in digits.iter_mut().enumerate().take(self.legs) {
            *digit = combination / self.stride[leg] % self.heights[leg].len();
        }
        std::array::from_fn(|tenth| {
            let mut heights = [Height { num: 0, den: 1 }; MAX_LEGS];
            for (leg, height) in heights.iter_mut().enumerate().take(self.legs) {
                *height = self.heights[leg][digits[leg]][tenth];
            }
            self.geometry.carrying(&heights[..self.legs])
        })
    }

    /// The combination's index from each leg's (vertical index, command).
    #[inline(always)]
    pub(crate) fn combination(&self, leg: usize, vertical_index: usize, command: usize) -> usize {
        (vertical_index * 2 + command) * self.stride[leg]
    }

    /// Carrying sets of a combination's tenths.
    #[inline(always)]
    pub(crate) fn carrying(&self, combination: usize) -> [u8; TENTHS] {
        match &self.table {
            Some(table) => *table[combination].get_or_init(|| self.compute_carrying(combination)),
            None => self.compute_carrying(combination),
        }
    }

    /// A leg's travel in each tenth, by (horizontal index, command).
    #[inline(always)]
    pub(crate) fn travel(&self, leg: usize, horizontal_index: usize, command: usize) -> &[i32; 10] {
        &self.travel[leg][horizontal_index * 2 + command]
    }

    /// One tenth's score from its carrying set and every leg's travel in it.
    #[inline(always)]
    pub(crate) fn tenth(&self, carrying: u8, travel: &[i32; MAX_LEGS]) -> TenthScore {
        let loaded = self
            .loads
            .as_ref()
            .and_then(|loads| loads[carrying as usize].as_ref());
        self.score_tenth(carrying, travel, loaded)
    }

    /// One tenth's score from its carrying set, every leg's travel in it and, for versions 4 and
    /// 5, the carrying feet's shares of the weight (the plain mean without them).
    #[inline(always)]
    fn score_tenth(
        &self,
        carrying: u8,
        travel: &[i32; MAX_LEGS],
        loaded: Option<&Loads>,
    ) -> TenthScore {
        let (mut right_sum, mut left_sum) = (0i64, 0i64);
        let (mut right, mut left) = (0usize, 0usize);
        for (leg, &leg_travel) in travel.iter().enumerate().take(self.legs) {
            if carrying >> leg & 1 == 0 {
                continue;
            }
            if leg.is_multiple_of(2) {
                right_sum += leg_travel as i64;
                right += 1;
            } else {
                left_sum += leg_travel as i64;
                left += 1;
            }
        }
        let carriers = right + left;
        if carriers == 0 {
            return TenthScore::default();
        }
        let mean_840 = |sum: i64, count: usize| {
            if count == 0 {
                0
            } else {
                sum * (840 / count as i64)
            }
        };
        let forward_ticks = match loaded {
            Some(loads) => {
                let numerator: i128 = (0..self.legs)
                    .filter(|&leg| carrying >> leg & 1 == 1)
                    .map(|leg| travel[leg] as i128 * loads.shares[leg])
                    .sum();
                round_half_away(numerator * TICKS_PER_TENTH_QUANTUM as i128, loads.den)
            }
            None => (right_sum + left_sum) * self.forward_per_tenth_quantum[carriers],
        };
        let weighted_turn = match (loaded, self.moving.is_some()) {
            (Some(loads), true) => {
                let numerator: i128 = (0..self.legs)
                    .filter(|&leg| carrying >> leg & 1 == 1)
                    .map(|leg| {
                        let side = if leg.is_multiple_of(2) { 2 } else { -2 };
                        side * travel[leg] as i128 * loads.shares[leg]
                    })
                    .sum();
                (numerator, loads.den)
            }
            _ => (0, 0),
        };
        let turn_ticks = if weighted_turn.1 == 0 {
            0
        } else {
            round_half_away(
                weighted_turn.0 * TICKS_PER_TENTH_QUANTUM as i128,
                weighted_turn.1,
            )
        };
        TenthScore {
            forward_ticks,
            turning_ticks: (right_sum * self.side_per_tenth_quantum[right]
                - left_sum * self.side_per_tenth_quantum[left])
                .abs(),
            turn_840: mean_840(right_sum, right) - mean_840(left_sum, left),
            weighted_turn,
            turn_ticks,
            carrying,
        }
    }

    /// The largest travel of any leg in each tenth (tenths of a quantum; for bounds).
    pub(crate) fn largest_travel(&self) -> [i64; TENTHS] {
        self.largest(|travel| travel.abs())
    }

    /// The largest positive travel of any leg in each tenth (tenths of a quantum).
    pub(crate) fn largest_push(&self) -> [i64; TENTHS] {
        self.largest(|travel| travel.max(0))
    }

    /// The largest `of(travel)` over every leg's transitions, per tenth (at least 0).
    fn largest(&self, of: impl Fn(i64) -> i64) -> [i64; TENTHS] {
        std::array::from_fn(|tenth| {
            self.travel
                .iter()
                .flatten()
                .map(|t| of(t[tenth] as i64))
                .max()
                .unwrap_or(0)
                .max(0)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(plan: BodyPlan, lifted: u16) -> Vec<Height> {
        (0..plan.legs())
            .map(|leg| Height {
                num: if lifted >> leg & 1 == 1 { 10_000 } else { 0 },
                den: 1,
            })
            .collect()
    }

    #[test]
    fn a_tripod_carries_itself_and_all_six_feet_down_carry_together() {
        let geometry = Geometry::of(BodyPlan::Six);
        assert_eq!(geometry.carrying(&flat(BodyPlan::Six, 0)), 0b11_1111);
        // Legs 0, 3, 4 down, the rest up: the tripod's triangle holds the centre.
        assert_eq!(
            geometry.carrying(&flat(BodyPlan::Six, 0b10_0110)),
            0b01_1001
        );
    }

    #[test]
    fn an_unstable_stance_tips_onto_the_lowest_lifted_feet() {
        let geometry = Geometry::of(BodyPlan::Six);
        // Only the right legs 0, 2, 4 down: the body tips left until its lifted left feet, all
        // equally high, touch; all six feet are then on one plane and all carry.
        assert_eq!(
            geometry.carrying(&flat(BodyPlan::Six, 0b10_1010)),
            0b11_1111
        );
        // A left foot lower than the other two: the body tips onto it alone.
        let mut heights = flat(BodyPlan::Six, 0b10_1010);
        heights[3] = Height { num: 5_000, den: 1 };
        assert_eq!(geometry.carrying(&heights), 0b01_1101);
    }

    /// The shares of a leg mask as fractions of the weight, per leg.
    fn shares(loads: &[Option<Loads>], mask: u16, legs: usize) -> Option<Vec<(i128, i128)>> {
        loads[mask as usize].map(|l| {
            (0..legs)
                .map(|leg| {
                    let (num, den) = l.share(leg);
                    let common = gcd128(num, den).max(1);
                    (num / common, den / common)
                })
                .collect()
        })
    }

    #[test]
    fn elastic_loads_of_hand_made_sets() {
        let six = elastic_loads(BodyPlan::Six);
        // The tripod: its middle foot, alone on its side, carries half.
        assert_eq!(
            shares(&six, 0b01_1001, 6).unwrap(),
            [(1, 4), (0, 1), (0, 1), (1, 2), (1, 4), (0, 1)]
        );
        // All six down: equal springs share alike (a plain mean would too, but a first feasible
        // subset, such as a diagonal pair, would not).
        assert_eq!(shares(&six, 0b11_1111, 6).unwrap(), [(1, 6); 6]);
        // A diagonal through the centre carries half each; front and rear pairs a quarter each.
        assert_eq!(
            shares(&six, 0b01_0010, 6).unwrap(),
            [(0, 1), (1, 2), (0, 1), (0, 1), (1, 2), (0, 1)]
        );
        assert_eq!(
            shares(&six, 0b11_0011, 6).unwrap(),
            [(1, 4), (1, 4), (0, 1), (0, 1), (1, 4), (1, 4)]
        );
        // Five feet, the rear left one lifted: every share differs, least on the front right
        // foot, the missing one's diagonal partner (physics/gaitd_physics/contacts.py's
        // `elastic_loads` gives the same fractions).
        assert_eq!(
            shares(&six, 0b01_1111, 6).unwrap(),
            [(1, 15), (1, 5), (1, 6), (3, 10), (4, 15), (0, 1)]
        );
        // A diagonal pair with two feet on one side of it: they cannot balance each other, so
        // the diagonal carries alone.
        assert_eq!(
            shares(&six, 0b01_0111, 6).unwrap(),
            [(0, 1), (1, 2), (0, 1), (0, 1), (1, 2), (0, 1)]
        );
        // One side's feet, or one foot, cannot hold the centre.
        assert_eq!(six[0b01_0101], None);
        assert_eq!(six[0b00_0001], None);
        assert_eq!(six[0], None);
        let eight = elastic_loads(BodyPlan::Eight);
        assert_eq!(shares(&eight, 0xFF, 8).unwrap(), [(1, 8); 8]);
    }

    #[test]
    fn elastic_loads_hold_the_centre_on_their_own_feet() {
        for plan in [BodyPlan::Six, BodyPlan::Eight] {
            let legs = plan.legs();
            let feet: Vec<(i64, i64)> = (0..legs).map(|l| plan.foot_half_units(l)).collect();
            for (mask, loads) in elastic_loads(plan).iter().enumerate() {
                let Some(loads) = loads else { continue };
                let (mut weight, mut moment_x, mut moment_y) = (0, 0, 0);
                for leg in 0..legs {
                    let (share, den) = loads.share(leg);
                    assert!(share >= 0 && den > 0, "{plan:?} {mask:#b}: {loads:?}");
                    assert!(share == 0 || mask >> leg & 1 == 1, "{mask:#b}: {loads:?}");
                    let (x, y) = plan.foot_half_units(leg);
                    weight += share;
                    moment_x += share * x as i128;
                    moment_y += share * y as i128;
                    assert_eq!(den, loads.den);
                }
                assert_eq!((weight, moment_x, moment_y), (loads.den, 0, 0), "{mask:#b}");
                // No subset of the mask holds it with less energy.
                let mut subset = mask;
                while subset != 0 {
                    if let Some(other) = least_norm_shares(&feet, subset as u16) {
                        let ((a, b), (c, d)) = (loads.energy(), other.energy());
                        assert!(a * d <= c * b, "{mask:#b} against {subset:#b}");
                    }
                    subset = (subset - 1) & mask;
                }
            }
        }
    }

    /// Version 5 finds the elastic shares by their optimality conditions, version 4 by comparing
    /// energies: at the nominal footprints the two agree on every set of feet.
    #[test]
    fn optimality_conditions_find_the_least_energy_shares() {
        for plan in [BodyPlan::Six, BodyPlan::Eight] {
            let feet: Vec<(i64, i64)> = (0..plan.legs()).map(|l| plan.foot_half_units(l)).collect();
            for (mask, loads) in elastic_loads(plan).iter().enumerate() {
                let found = elastic_shares_at(&feet, mask as u8).map(|l| reduced(l.shares, l.den));
                assert_eq!(found, *loads, "{plan:?} {mask:#b}");
            }
        }
    }

    /// Version 5's footprints at the tenths of a move, in the model's integer scale.
    fn moving_feet(plan: BodyPlan, backs_quanta: &[i64]) -> Vec<(i64, i64)> {
        let axis = Axis::build(0, 20_000, 10_000).unwrap();
        let rates: Vec<(i64, i64, i64)> = vec![(10_000, 10_000, 1000); plan.legs()];
        let moving = Moving::build(plan, &vec![axis; plan.legs()], &rates);
        (0..plan.legs())
            .map(|leg| {
                let (x, y) = moving.nominal[leg];
                (x, y - moving.per_quantum * 20 * backs_quanta[leg])
            })
            .collect()
    }

    #[test]
    fn moving_footprints_follow_the_strokes_along_the_body() {
        // Six legs: a half body-unit along the body is 100 / 3 u, so over 20 000 x 3 a foot's
        // nominal y of 2 half units is 4 000 000, and all the way forward it sits 10 u (600 000)
        // ahead of that; at the middle of its 20 u stroke it is at its nominal place.
        let forward = moving_feet(BodyPlan::Six, &[0; 6]);
        assert_eq!(forward[0], (1, 4_000_000 + 600_000));
        assert_eq!(forward[5], (-1, -4_000_000 + 600_000));
        let middle = moving_feet(BodyPlan::Six, &[10_000; 6]);
        assert_eq!(middle[0], (1, 4_000_000));
        assert_eq!(middle[3], (-1, 0));
    }

    #[test]
    fn a_diagonal_off_the_centre_tips_the_body_onto_a_third_foot() {
        let plan = BodyPlan::Six;
        // Legs 1 and 4 (the front-left and rear-right feet) down, the rest lifted. At mid-stroke
        // the diagonal passes through the centre: a knife edge, half each.
        let down = 0b01_0010u8;
        let heights: Vec<Height> = flat(plan, !down as u16 & 0b11_1111);
        let middle = moving_feet(plan, &[10_000; 6]);
        let at_middle = Geometry::at(&middle).carrying(&heights);
        assert_eq!(at_middle, down);
        let loads = elastic_shares_at(&middle, at_middle).unwrap();
        assert_eq!((loads.share(1), loads.share(4)), ((1, 2), (1, 2)));
        // Both pushed back 5 u: the diagonal now passes behind the centre, so the body tips
        // forward onto the lowest lifted feet ahead of it, the front-right foot 0 (the middle-left
        // foot 3 is equally high, and all the lifted feet lie on one plane).
        let mut backs = [10_000; 6];
        backs[1] = 15_000;
        backs[4] = 15_000;
        let pushed = moving_feet(plan, &backs);
        let carrying = Geometry::at(&pushed).carrying(&heights);
        assert_eq!(carrying & down, down, "{carrying:#b}");
        assert_ne!(carrying, down, "{carrying:#b}");
        let loads = elastic_shares_at(&pushed, carrying).unwrap();
        let (mut weight, mut moment_x, mut moment_y) = (0i128, 0i128, 0i128);
        for (leg, &(x, y)) in pushed.iter().enumerate() {
            let (share, den) = loads.share(leg);
            assert!(share >= 0 && den > 0);
            weight += share;
            moment_x += share * x as i128;
            moment_y += share * y as i128;
        }
        assert_eq!((weight, moment_x, moment_y), (loads.den, 0, 0));
    }

    #[test]
    fn rounding_is_half_away_from_zero() {
        assert_eq!(round_half_away(5, 2), 3);
        assert_eq!(round_half_away(-5, 2), -3);
        assert_eq!(round_half_away(4, 3), 1);
        assert_eq!(round_half_away(-5, 3), -2);
        assert_eq!(round_half_away(0, 7), 0);
    }

    #[test]
    fn feet_all_equally_high_all_carry() {
        // Heights are the feet's, relative to the body: with every foot raised alike the body
        // sinks until they all touch the floor again.
        let geometry = Geometry::of(BodyPlan::Eight);
        assert_eq!(geometry.carrying(&flat(BodyPlan::Eight, 0xFF)), 0xFF);
    }

    #[test]
    fn travel_in_tenths_arrives_early_when_the_rate_outruns_the_distance() {
        let axis = Axis::build(0, 15_000, 10_000).unwrap();
        let travel = leg_travel(&axis, 10_000);
        // From 0, command 1 (back): 10 u in ten equal tenths of 1 u (10 000 tenth-quanta each).
        assert_eq!(travel[1], [10_000; TENTHS]);
        // From 10 u, command 1: 5 u, done halfway.
        let ten = axis.positions.iter().position(|&p| p == 10_000).unwrap();
        assert_eq!(
            travel[ten * 2 + 1],
            [10_000, 10_000, 10_000, 10_000, 10_000, 0, 0, 0, 0, 0]
        );
    }

    /// docs/model.md's definition read literally, as physics/gaitd_physics/contacts.py does it:
    /// every plane through three feet (and the level plane), those with no foot below, the highest
    /// at the centre, the feet common to all of those.
    fn carrying_by_definition(plan: BodyPlan, heights: &[Height]) -> u8 {
        use num_like::Ratio;
        let legs = plan.legs();
        let feet: Vec<(i64, i64)> = (0..legs).map(|leg| plan.foot_half_units(leg)).collect();
        let z: Vec<Ratio> = heights.iter().map(|h| Ratio::new(h.num, h.den)).collect();
        // (height at the centre, feet on the plane) of each supporting plane.
        let mut planes: Vec<(Ratio, u8)> = Vec::new();
        if z.iter().all(|h| h.num >= 0) {
            let on = (0..legs)
                .filter(|&l| z[l].num == 0)
                .fold(0u8, |m, l| m | 1 << l);
            planes.push((Ratio::new(0, 1), on));
        }
        for a in 0..legs {
            for b in a + 1..legs {
                for c in b + 1..legs {
                    let area = area2(feet[a], feet[b], feet[c]);
                    if area == 0 {
                        continue;
                    }
                    // Height under (x, y): barycentric weights over the area.
                    let at = |p: (i64, i64)| {
                        let w = plane_weights(feet[a], feet[b], feet[c], p);
                        z[a].scale(w[1])
                            .add(z[b].scale(w[2]))
                            .add(z[c].scale(w[3]))
                            .divide(w[0])
                    };
                    let mut on = 0u8;
                    let supporting = (0..legs).all(|k| {
                        let below = at(feet[k]);
                        match z[k].cmp_to(&below) {
                            std::cmp::Ordering::Less => false,
                            std::cmp::Ordering::Equal => {
                                on |= 1 << k;
                                true
                            }
                            std::cmp::Ordering::Greater => true,
                        }
                    });
                    if supporting {
                        planes.push((at((0, 0)), on));
                    }
                }
            }
        }
        let highest = planes
            .iter()
            .map(|p| p.0)
            .max_by(|x, y| x.cmp_to(y))
            .unwrap();
        planes
            .iter()
            .filter(|p| p.0.cmp_to(&highest) == std::cmp::Ordering::Equal)
            .fold(u8::MAX, |m, p| m & p.1)
    }

    mod num_like {
        //! Just enough exact fractions (i128) for the literal definition.
        #[derive(Copy, Clone, Debug)]
        pub struct Ratio {
            pub num: i128,
            pub den: i128,
        }
        impl Ratio {
            pub fn new(num: i64, den: i64) -> Ratio {
                Ratio {
                    num: num as i128,
                    den: den as i128,
                }
                .reduced()
            }
            fn reduced(self) -> Ratio {
                let (mut a, mut b) = (self.num.abs(), self.den.abs());
                while b != 0 {
                    (a, b) = (b, a % b);
                }
                let g = a.max(1) * self.den.signum();
                Ratio {
                    num: self.num / g,
                    den: self.den / g,
                }
            }
            pub fn scale(self, by: i64) -> Ratio {
                Ratio {
                    num: self.num * by as i128,
                    den: self.den,
                }
                .reduced()
            }
            pub fn add(self, other: Ratio) -> Ratio {
                Ratio {
                    num: self.num * other.den + other.num * self.den,
                    den: self.den * other.den,
                }
                .reduced()
            }
            pub fn divide(self, by: i64) -> Ratio {
                Ratio {
                    num: self.num,
                    den: self.den * by as i128,
                }
                .reduced()
            }
            pub fn cmp_to(&self, other: &Ratio) -> std::cmp::Ordering {
                (self.num * other.den).cmp(&(other.num * self.den))
            }
        }
    }

    mod agrees_with_the_definition {
        use super::*;
        use proptest::prelude::*;

        fn heights(legs: usize) -> impl Strategy<Value = Vec<Height>> {
            // Few distinct values, so that ties (feet on one plane, the centre on an edge) are
            // common; denominators as lift times give them.
            let height = (
                prop_oneof![Just(0i64), Just(5), Just(10), -3i64..=12],
                prop_oneof![Just(1i64), Just(20), Just(3), Just(7)],
            )
                .prop_map(|(num, den)| Height {
                    num: num * den / 2,
                    den,
                });
            prop::collection::vec(height, legs)
        }

        /// The geometry against the definition, its two plane tests against each other, and
        /// version 4's shares for every carrying set it finds.
        fn agrees(plan: BodyPlan, heights: &[Height]) -> Result<(), TestCaseError> {
            let geometry = Geometry::of(plan);
            let carrying = geometry.carrying(heights);
            prop_assert_eq!(carrying, carrying_by_definition(plan, heights));
            prop_assert_eq!(geometry.carrying_with(heights, Geometry::above), carrying);
            // Version 4 never falls back to the plain mean: every carrying set holds the centre.
            prop_assert!(carrying == 0 || elastic_loads(plan)[carrying as usize].is_some());
            Ok(())
        }

        proptest! {
            #[test]
            fn six_legs(heights in heights(6)) {
                agrees(BodyPlan::Six, &heights)?;
            }

            #[test]
            fn eight_legs(heights in heights(8)) {
                agrees(BodyPlan::Eight, &heights)?;
            }
        }
    }
}
