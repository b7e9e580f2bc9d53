//! The numeric policy of occupancy cells: log-odds updates and their clamps.
//!
//! Cells hold int8 log odds `l = log(p / (1 - p))` in scaled units. An observation adds
//! `hit` (beam ended here) or subtracts `miss` (beam passed through), saturating at
//! [`LOG_ODDS_MIN`, `LOG_ODDS_MAX`] so that a cell can always change its mind
//! (Probabilistic Robotics, section 9.2, with integer clamping as in the course code).

/// Largest log odds a cell may hold.
pub const LOG_ODDS_MAX: i8 = 127;
/// Smallest log odds a cell may hold (symmetric with the maximum).
pub const LOG_ODDS_MIN: i8 = -127;

/// Adds `delta` to a cell, saturating at the clamps.
#[inline]
pub fn add_saturating(cell: i8, delta: i8) -> i8 {
    (cell as i16 + delta as i16).clamp(LOG_ODDS_MIN as i16, LOG_ODDS_MAX as i16) as i8
}

/// True when a cell counts as occupied (strictly positive log odds).
#[inline]
pub fn is_occupied(cell: i8) -> bool {
    cell > 0
}

/// True when a cell counts as free (strictly negative log odds).
#[inline]
pub fn is_free(cell: i8) -> bool {
    cell < 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturates_at_both_ends() {
        assert_eq!(add_saturating(125, 3), 127);
        assert_eq!(add_saturating(127, 3), 127);
        assert_eq!(add_saturating(-126, -1), -127);
        assert_eq!(add_saturating(-127, -1), -127);
        assert_eq!(add_saturating(-127, -128), -127);
        assert_eq!(add_saturating(0, 3), 3);
        assert_eq!(add_saturating(2, -1), 1);
    }

    #[test]
    fn repeated_hits_reach_the_clamp_and_misses_bring_it_back() {
        let mut c = 0i8;
        for _ in 0..100 {
            c = add_saturating(c, 3);
        }
        assert_eq!(c, LOG_ODDS_MAX);
        for _ in 0..127 {
            c = add_saturating(c, -1);
        }
        assert_eq!(c, 0);
    }
}
