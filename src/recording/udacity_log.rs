//! Parsing one line of a `driving_log.csv` from any Udacity-era tool (the README's "Reading old
//! data" lists the variants seen in real logs).
//!
//! The Unity sim writes unquoted fields, so a comma inside a save path or a comma decimal
//! separator (a .NET culture such as de-DE) splits a field in two. Rather than give up on such
//! rows, the parser rebuilds them: each of the three path fields runs until a token ends in an
//! image extension, and the remaining tokens are regrouped into the four numbers, where a
//! group of two is `integer,fraction` (a .NET "G" fraction never ends in `0`) and each value
//! has to be in its plausible range.

/// The fields of one row, paths exactly as written (trimmed).
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedRow {
    /// Center, left and right image paths; empty when a camera is absent.
    pub paths: [String; 3],
    /// Steering, -1..1.
    pub steering: f64,
    /// Throttle.
    pub throttle: f64,
    /// Brake.
    pub brake: f64,
    /// Speed, mph.
    pub speed: f64,
}

const NUMBER_NAMES: [&str; 4] = ["steering", "throttle", "brake", "speed"];
/// Plausible ranges used only to resolve comma-decimal rows; plain rows are taken as written.
const PLAUSIBLE: [(f64, f64); 4] = [(-1.5, 1.5), (-1.5, 1.5), (-1.5, 1.5), (-1.0, 400.0)];

/// Parses a number as .NET, Python or Rust print it: `0`, `-0.5000001`, `1.209574E-06`,
/// `0.45846850000000006`. Infinities and NaN are rejected.
pub fn parse_number(text: &str) -> Option<f64> {
    let v: f64 = text.trim().parse().ok()?;
    v.is_finite().then_some(v)
}

fn is_image_path(token: &str) -> bool {
    let lower = token.to_ascii_lowercase();
    [".jpg", ".jpeg", ".png"].iter().any(|ext| lower.ends_with(ext))
}

/// True when `line` is a header (its fourth field is not a number), as some tools write one.
pub fn is_header(line: &str) -> bool {
    let fourth = line.split(',').nth(3).map(str::trim);
    parse_line(line).is_err() && fourth.is_some_and(|f| parse_number(f).is_none())
}

/// Parses one data line (without its line ending). The error says which field is wrong.
pub fn parse_line(line: &str) -> Result<ParsedRow, String> {
    let tokens: Vec<&str> = line.split(',').map(str::trim).collect();
    // When a path had to be rejoined and the row still fails, the first path that did not end
    // in an image extension is the likelier culprit than whatever failed downstream.
    let mut suspect: Option<String> = None;
    parse_tokens(&tokens, &mut suspect).map_err(|e| suspect.unwrap_or(e))
}

fn parse_tokens(tokens: &[&str], suspect: &mut Option<String>) -> Result<ParsedRow, String> {
    let mut next = 0;
    let mut paths: [String; 3] = Default::default();
    for (camera, path) in ["center", "left", "right"].iter().zip(&mut paths) {
        let Some(&first) = tokens.get(next) else {
            return Err(format!("the {camera} image path is missing"));
        };
        next += 1;
        if first.is_empty() {
            continue;
        }
        let not_an_image =
            || format!("the {camera} image path `{first}` does not end in .jpg, .jpeg or .png");
        let mut joined = first.to_owned();
        while !is_image_path(&joined) {
            suspect.get_or_insert_with(not_an_image);
            // Only a path with a comma in it continues into the next token, and it must still
            // leave four numbers behind.
            match tokens.get(next) {
                Some(t) if tokens.len() - next > 4 => {
                    joined.push(',');
                    joined.push_str(t);
                    next += 1;
                }
                _ => return Err(not_an_image()),
            }
        }
        *path = joined;
    }
    let rest = &tokens[next..];
    let numbers = match rest.len() {
        4 => {
            let mut out = [0.0; 4];
            for (i, t) in rest.iter().enumerate() {
                out[i] = parse_number(t)
                    .ok_or_else(|| format!("{} `{t}` is not a number", NUMBER_NAMES[i]))?;
            }
            out
        }
        5..=8 => regroup_comma_decimals(rest).ok_or_else(|| {
            format!(
                "{} fields after the image paths cannot be read as steering, throttle, brake \
                 and speed",
                rest.len()
            )
        })?,
        n => {
            return Err(format!(
                "expected 4 numbers (steering, throttle, brake, speed) after the image paths, \
                 found {n}"
            ));
        }
    };
    let [steering, throttle, brake, speed] = numbers;
    Ok(ParsedRow { paths, steering, throttle, brake, speed })
}

/// Regroups tokens split at comma decimals into four numbers, or `None` when no grouping
/// gives four plausible values. It works from the end and tries a split decimal before a
/// whole number at each step, so when a row is ambiguous (`0,12,5`: brake 0.12 and speed 5,
/// or brake 0 and speed 12.5) the speed, which is almost never a whole number, wins.
fn regroup_comma_decimals(tokens: &[&str]) -> Option<[f64; 4]> {
    fn go(tokens: &[&str], out: &mut [f64; 4], filled: usize) -> bool {
        if filled == 4 {
            return tokens.is_empty();
        }
        let k = 3 - filled;
        let (lo, hi) = PLAUSIBLE[k];
        let ok = |v: f64| (lo..=hi).contains(&v);
        if let [rest @ .., int, frac] = tokens
            && let Some(v) = join_decimal(int, frac)
            && ok(v)
        {
            out[k] = v;
            if go(rest, out, filled + 1) {
                return true;
            }
        }
        // A lone token with an exponent is the fraction half of a split number.
        if let [rest @ .., one] = tokens
            && !one.contains(['e', 'E'])
            && let Some(v) = parse_number(one)
            && ok(v)
        {
            out[k] = v;
            return go(rest, out, filled + 1);
        }
        false
    }
    let mut out = [0.0; 4];
    go(tokens, &mut out, 0).then_some(out)
}

/// `-0` + `5000001` → `-0.5000001`; `1` + `209574E-06` → `1.209574E-06`.
fn join_decimal(int: &str, frac: &str) -> Option<f64> {
    let digits = int.strip_prefix('-').unwrap_or(int);
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let mantissa = frac.split(['e', 'E']).next().unwrap_or_default();
    if mantissa.is_empty()
        || !mantissa.bytes().all(|b| b.is_ascii_digit())
        || mantissa.ends_with('0')
    {
        return None;
    }
    parse_number(&format!("{int}.{frac}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_unity_simulator_row() {
        let r = parse_line(
            r"C:\Users\User\Documents\Self-Driving Car - deep learning\IMG\center_2019_03_02_10_11_12_123.jpg,C:\Users\User\Documents\Self-Driving Car - deep learning\IMG\left_2019_03_02_10_11_12_123.jpg,C:\Users\User\Documents\Self-Driving Car - deep learning\IMG\right_2019_03_02_10_11_12_123.jpg,-0.5000001,1,0,1.209574E-06",
        )
        .unwrap();
        assert!(r.paths[0].ends_with(r"IMG\center_2019_03_02_10_11_12_123.jpg"));
        assert_eq!(
            (r.steering, r.throttle, r.brake, r.speed),
            (-0.500_000_1, 1.0, 0.0, 1.209_574e-6)
        );
    }

    #[test]
    fn reads_comma_space_rows_and_headers() {
        let header = "center,left,right,steering,throttle,brake,speed";
        assert!(is_header(header));
        let line = "IMG/center_2016_12_01_13_30_48_287.jpg, IMG/left_2016_12_01_13_30_48_287.jpg, IMG/right_2016_12_01_13_30_48_287.jpg, 0, 0, 0, 22.14829";
        assert!(!is_header(line));
        let r = parse_line(line).unwrap();
        assert_eq!(r.paths[2], "IMG/right_2016_12_01_13_30_48_287.jpg");
        assert_eq!(r.speed, 22.148_29);
    }

    #[test]
    fn center_only_rows_have_empty_side_paths() {
        let r = parse_line("IMG/center_2026_01_01_00_00_00_000.jpg,,,0.1,0.5,0,30.5").unwrap();
        assert_eq!(r.paths[1], "");
        assert_eq!(r.paths[2], "");
        assert_eq!(r.throttle, 0.5);
    }

    #[test]
    fn a_comma_in_the_save_folder_is_rejoined() {
        let r = parse_line("/data/run 1, wet/IMG/center_a.jpg,/data/run 1, wet/IMG/left_a.jpg,/data/run 1, wet/IMG/right_a.jpg,0.25,1,0,30").unwrap();
        assert_eq!(r.paths[0], "/data/run 1,wet/IMG/center_a.jpg");
        assert_eq!(r.steering, 0.25);
    }

    #[test]
    fn comma_decimals_are_regrouped() {
        let r = parse_line("IMG/c.jpg,IMG/l.jpg,IMG/r.jpg,-0,5000001,0,35,0,22,14829").unwrap();
        assert_eq!(
            (r.steering, r.throttle, r.brake, r.speed),
            (-0.500_000_1, 0.35, 0.0, 22.148_29)
        );
        let r = parse_line("IMG/c.jpg,IMG/l.jpg,IMG/r.jpg,0,1,0,1,209574E-06").unwrap();
        assert_eq!((r.steering, r.throttle, r.brake, r.speed), (0.0, 1.0, 0.0, 1.209_574e-6));
    }

    #[test]
    fn errors_name_the_field() {
        let e = parse_line("IMG/c.jpg,IMG/l.jpg,IMG/r.jpg,left,1,0,3").unwrap_err();
        assert!(e.contains("steering `left`"), "{e}");
        let e = parse_line("IMG/c.txt,IMG/l.jpg,IMG/r.jpg,0,1,0,3").unwrap_err();
        assert!(e.contains("center image path `IMG/c.txt`"), "{e}");
        let e = parse_line("IMG/c.jpg,IMG/l.jpg,IMG/r.jpg,0,1").unwrap_err();
        assert!(e.contains("found 2"), "{e}");
        assert!(parse_line("IMG/c.jpg,IMG/l.jpg,IMG/r.jpg,0,1,0,inf").is_err());
    }
}
