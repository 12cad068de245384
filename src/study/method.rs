//! The method's published results (its Tables III and IV), to print and plot beside a study's.

use super::spec::Compare;

/// One row of the method's tables: every row completed its 5 laps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MethodRow {
    /// Laps of training data.
    pub laps: u32,
    /// Max stable speed, mph.
    pub speed_mph: f64,
    /// Average lap time, s.
    pub alt_s: f64,
    /// Edge check passed.
    pub edge: bool,
}

const fn row(laps: u32, speed_mph: f64, alt_s: f64, edge: bool) -> MethodRow {
    MethodRow { laps, speed_mph, alt_s, edge }
}

/// Table III: Track 1 (a speedway of about 1.6 miles), data recorded at 80 mph.
pub const TABLE3: [MethodRow; 7] = [
    row(10, 30.0, 195.8, true),
    row(15, 50.0, 117.7, false),
    row(20, 50.0, 116.5, true),
    row(35, 50.0, 116.1, true),
    row(45, 60.0, 99.4, false),
    row(55, 60.0, 98.37, true),
    row(65, 70.0, 84.19, true),
];

/// Table IV: Track 2 (a technical track of about 2.3 miles), data recorded at 60 mph.
pub const TABLE4: [MethodRow; 7] = [
    row(5, 10.0, 839.5, true),
    row(10, 30.0, 278.2, true),
    row(15, 40.0, 211.4, false),
    row(20, 40.0, 209.9, true),
    row(25, 50.0, 158.1, false),
    row(40, 50.0, 158.8, true),
    row(50, 60.0, 142.4, true),
];

/// The table a study compares with, and its title.
pub fn table(compare: Compare) -> Option<(&'static str, &'static [MethodRow])> {
    match compare {
        Compare::Table3 => Some(("Table III (Track 1, data at 80 mph)", &TABLE3)),
        Compare::Table4 => Some(("Table IV (Track 2, data at 60 mph)", &TABLE4)),
        Compare::None => None,
    }
}
