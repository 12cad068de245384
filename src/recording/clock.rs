//! Wall-clock stamps for session files: the Udacity image-name timestamp
//! (`YYYY_MM_DD_HH_MM_SS_mmm`) and RFC 3339 times for `session.toml` and the edit journal.
//!
//! pitwall writes stamps in UTC (the Unity sim writes local time; only differences between
//! stamps matter to readers, and UTC never jumps at a daylight-saving change). The civil-date
//! conversion is Howard Hinnant's `days_from_civil` / `civil_from_days`, exact for every date
//! in the proleptic Gregorian calendar, so no date crate is needed for it.

use std::time::{SystemTime, UNIX_EPOCH};

/// Milliseconds since the Unix epoch, now.
pub fn now_unix_ms() -> i64 {
    match SystemTime::now().duration_since(UNIX_EPOCH) {
        Ok(d) => i64::try_from(d.as_millis()).unwrap_or(i64::MAX),
        // A clock set before 1970: count backwards rather than fail a recording over it.
        Err(e) => -i64::try_from(e.duration().as_millis()).unwrap_or(i64::MAX),
    }
}

/// A seed for a session's randomised world, from the clock (small enough to read and type).
pub fn session_seed() -> u64 {
    let nanos = match SystemTime::now().duration_since(UNIX_EPOCH) {
        Ok(d) => d.as_nanos() as u64,
        Err(_) => 0,
    };
    crate::sim::rng::SplitMix64::new(nanos).next_u64() >> 40
}

/// A calendar time with millisecond precision, UTC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Civil {
    /// Year.
    pub year: i64,
    /// Month, 1..=12.
    pub month: u32,
    /// Day of the month, 1..=31.
    pub day: u32,
    /// Hour, 0..=23.
    pub hour: u32,
    /// Minute, 0..=59.
    pub minute: u32,
    /// Second, 0..=59.
    pub second: u32,
    /// Millisecond, 0..=999.
    pub milli: u32,
}

impl Civil {
    /// The calendar time of `unix_ms`.
    pub fn from_unix_ms(unix_ms: i64) -> Self {
        let days = unix_ms.div_euclid(86_400_000);
        let ms_of_day = unix_ms.rem_euclid(86_400_000) as u32;
        let (year, month, day) = civil_from_days(days);
        Self {
            year,
            month,
            day,
            hour: ms_of_day / 3_600_000,
            minute: ms_of_day / 60_000 % 60,
            second: ms_of_day / 1000 % 60,
            milli: ms_of_day % 1000,
        }
    }

    /// Milliseconds since the Unix epoch.
    pub fn unix_ms(self) -> i64 {
        let days = days_from_civil(self.year, self.month, self.day);
        days * 86_400_000
            + i64::from(self.hour) * 3_600_000
            + i64::from(self.minute) * 60_000
            + i64::from(self.second) * 1000
            + i64::from(self.milli)
    }

    /// `YYYY_MM_DD_HH_MM_SS_mmm`, as in Udacity image names.
    pub fn stamp(self) -> String {
        format!(
            "{:04}_{:02}_{:02}_{:02}_{:02}_{:02}_{:03}",
            self.year, self.month, self.day, self.hour, self.minute, self.second, self.milli
        )
    }

    /// `YYYY-MM-DDTHH:MM:SS.mmmZ`.
    pub fn rfc3339(self) -> String {
        format!(
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z",
            self.year, self.month, self.day, self.hour, self.minute, self.second, self.milli
        )
    }

    /// Parses `YYYY_MM_DD_HH_MM_SS_mmm`; `None` unless every field is in range.
    pub fn parse_stamp(stamp: &str) -> Option<Self> {
        let b = stamp.as_bytes();
        if b.len() != 23 {
            return None;
        }
        let num = |from: usize, len: usize| -> Option<u32> {
            let digits = b.get(from..from + len)?;
            digits.iter().try_fold(0u32, |acc, &c| {
                c.is_ascii_digit().then(|| acc * 10 + u32::from(c - b'0'))
            })
        };
        for sep in [4, 7, 10, 13, 16, 19] {
            if b[sep] != b'_' {
                return None;
            }
        }
        let c = Self {
            year: i64::from(num(0, 4)?),
            month: num(5, 2)?,
            day: num(8, 2)?,
            hour: num(11, 2)?,
            minute: num(14, 2)?,
            second: num(17, 2)?,
            milli: num(20, 3)?,
        };
        let valid = (1..=12).contains(&c.month)
            && (1..=days_in_month(c.year, c.month)).contains(&c.day)
            && c.hour < 24
            && c.minute < 60
            && c.second < 60;
        valid.then_some(c)
    }
}

fn days_in_month(year: i64, month: u32) -> u32 {
    match month {
        2 if year % 4 == 0 && (year % 100 != 0 || year % 400 == 0) => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

fn days_from_civil(year: i64, month: u32, day: u32) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y.rem_euclid(400);
    let mp = i64::from((month + 9) % 12);
    let doy = (153 * mp + 2) / 5 + i64::from(day) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// Now as RFC 3339, UTC.
pub fn now_rfc3339() -> String {
    Civil::from_unix_ms(now_unix_ms()).rfc3339()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_dates_convert_both_ways() {
        // 2016-12-01 13:30:48.287 UTC, a stamp from Udacity's sample dataset.
        let c = Civil::parse_stamp("2016_12_01_13_30_48_287").unwrap();
        assert_eq!(c.unix_ms(), 1_480_599_048_287);
        assert_eq!(Civil::from_unix_ms(1_480_599_048_287), c);
        assert_eq!(c.rfc3339(), "2016-12-01T13:30:48.287Z");
        assert_eq!(Civil::from_unix_ms(0).stamp(), "1970_01_01_00_00_00_000");
        assert_eq!(Civil::from_unix_ms(951_782_400_000).stamp(), "2000_02_29_00_00_00_000");
        assert_eq!(Civil::from_unix_ms(-1).stamp(), "1969_12_31_23_59_59_999");
    }

    #[test]
    fn every_day_for_four_centuries_round_trips() {
        for days in (-146_097..146_097).step_by(7) {
            let ms = days * 86_400_000 + 12_345_678;
            let c = Civil::from_unix_ms(ms);
            assert_eq!(c.unix_ms(), ms);
            assert_eq!(
                Civil::parse_stamp(&c.stamp()).map(Civil::unix_ms),
                (c.year >= 0 && c.year < 10_000).then_some(ms)
            );
        }
    }

    #[test]
    fn malformed_stamps_are_rejected() {
        for bad in [
            "2016_12_01_13_30_48",
            "2016-12-01_13_30_48_287",
            "2016_13_01_13_30_48_287",
            "2017_02_29_13_30_48_287",
            "2016_12_01_24_30_48_287",
            "2016_12_01_13_30_4x_287",
        ] {
            assert_eq!(Civil::parse_stamp(bad), None, "{bad}");
        }
    }
}
