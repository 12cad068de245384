//! The Udacity simulator's wire format: Engine.IO v3 packets carrying Socket.IO v2 events, as
//! the Unity client speaks them (the README's "The Udacity simulator" lists its quirks). Pure
//! functions, so recorded traces replay through them in tests.

use std::sync::Arc;

use base64::Engine as _;
use serde_json::Value;

use crate::sim::Controls;

/// Degrees of steering at full lock in the Unity sim.
pub const MAX_STEER_DEG: f64 = 25.0;

/// One telemetry message.
#[derive(Debug, Clone, PartialEq)]
pub struct Telemetry {
    /// Steering at the wheels, degrees, positive right.
    pub steering_deg: f64,
    /// Throttle, 0..1.
    pub throttle: f64,
    /// Speed, mph.
    pub speed_mph: f64,
    /// The center camera, JPEG.
    pub jpeg: Arc<[u8]>,
}

impl Telemetry {
    /// Steering as a command, -1..1.
    pub fn steering(&self) -> f64 {
        (self.steering_deg / MAX_STEER_DEG).clamp(-1.0, 1.0)
    }
}

/// A message as received (either direction).
#[derive(Debug, Clone, PartialEq)]
pub enum Packet {
    /// Engine.IO open, with the session id.
    Open(String),
    /// Engine.IO close (`1`).
    Close,
    /// Engine.IO ping (`2`), with its payload.
    Ping(String),
    /// Engine.IO pong (`3`).
    Pong(String),
    /// Engine.IO noop (`6`).
    Noop,
    /// Socket.IO connect (`40`).
    Connect,
    /// Socket.IO disconnect (`41`).
    Disconnect,
    /// `telemetry` with data.
    Telemetry(Box<Telemetry>),
    /// `telemetry` with `null`: the user is driving by hand.
    ManualTelemetry,
    /// `steer` (server to sim).
    Steer(Controls),
    /// `manual` (server to sim).
    Manual,
    /// Any other event, by name; ignored like the sim ignores it.
    Other(String),
}

/// Why a message could not be read; the text says what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct WireError(pub String);

fn err<T>(m: impl Into<String>) -> Result<T, WireError> {
    Err(WireError(m.into()))
}

/// Reads one text message.
pub fn parse(text: &str) -> Result<Packet, WireError> {
    let mut chars = text.chars();
    let Some(kind) = chars.next() else { return err("an empty message") };
    let rest = chars.as_str();
    match kind {
        '0' => {
            let v: Value = serde_json::from_str(rest)
                .map_err(|e| WireError(format!("open packet is not JSON: {e}")))?;
            match v.get("sid").and_then(Value::as_str) {
                Some(sid) => Ok(Packet::Open(sid.to_owned())),
                None => err("open packet without a string `sid`"),
            }
        }
        '1' => Ok(Packet::Close),
        '2' => Ok(Packet::Ping(rest.to_owned())),
        '3' => Ok(Packet::Pong(rest.to_owned())),
        '6' => Ok(Packet::Noop),
        '4' => parse_socket(rest),
        other => err(format!("unknown Engine.IO packet type `{other}`")),
    }
}

fn parse_socket(text: &str) -> Result<Packet, WireError> {
    let mut chars = text.chars();
    match chars.next() {
        Some('0') => Ok(Packet::Connect),
        Some('1') => Ok(Packet::Disconnect),
        Some('2') => parse_event(chars.as_str()),
        Some(other) => err(format!("unsupported Socket.IO packet type `{other}`")),
        None => err("a message packet without a Socket.IO type"),
    }
}

fn parse_event(text: &str) -> Result<Packet, WireError> {
    // An optional namespace (`/name,`), then an optional ack id, then the JSON array.
    let text = match text.strip_prefix('/') {
        Some(ns) => ns.split_once(',').map_or("", |(_, rest)| rest),
        None => text,
    };
    let text = text.trim_start_matches(|c: char| c.is_ascii_digit());
    let v: Value = serde_json::from_str(text)
        .map_err(|e| WireError(format!("event payload is not a JSON array: {e}")))?;
    let Value::Array(items) = v else { return err("event payload is not a JSON array") };
    let (name, data) = match items.as_slice() {
        [Value::String(name)] => (name.as_str(), &Value::Null),
        [Value::String(name), data] => (name.as_str(), data),
        _ => return err("an event must be [name] or [name, data]"),
    };
    match name {
        "telemetry" if data.is_null() => Ok(Packet::ManualTelemetry),
        "telemetry" => parse_telemetry(data).map(|t| Packet::Telemetry(Box::new(t))),
        "steer" => parse_steer(data).map(Packet::Steer),
        "manual" => Ok(Packet::Manual),
        other => Ok(Packet::Other(other.to_owned())),
    }
}

/// A number the way the sim writes it: a JSON string in .NET "N4" (`"-1.2500"`, or `"0,5000"`
/// under a comma-decimal culture, or an exponent), or a plain JSON number.
fn number(data: &Value, field: &str) -> Result<f64, WireError> {
    let v = match data.get(field) {
        Some(Value::String(s)) => {
            let s = s.trim();
            let s = if s.contains('.') { s.replace(',', "") } else { s.replace(',', ".") };
            s.parse::<f64>().map_err(|_| WireError(format!("`{field}` is not a number: {s:?}")))?
        }
        Some(Value::Number(n)) => n.as_f64().unwrap_or(f64::NAN),
        Some(_) => return err(format!("`{field}` is neither a string nor a number")),
        None => return err(format!("`{field}` is missing")),
    };
    if v.is_finite() { Ok(v) } else { err(format!("`{field}` is not finite")) }
}

fn parse_telemetry(data: &Value) -> Result<Telemetry, WireError> {
    if !data.is_object() {
        return err("telemetry data is not an object");
    }
    let Some(Value::String(image)) = data.get("image") else {
        return err("`image` is missing or not a string");
    };
    let jpeg = base64::engine::general_purpose::STANDARD
        .decode(image.trim())
        .map_err(|e| WireError(format!("`image` is not base64: {e}")))?;
    if !jpeg.starts_with(&[0xFF, 0xD8]) {
        return err("`image` is not a JPEG");
    }
    Ok(Telemetry {
        steering_deg: number(data, "steering_angle")?,
        throttle: number(data, "throttle")?,
        speed_mph: number(data, "speed")?,
        jpeg: jpeg.into(),
    })
}

fn parse_steer(data: &Value) -> Result<Controls, WireError> {
    let steering = number(data, "steering_angle")?.clamp(-1.0, 1.0);
    let throttle = number(data, "throttle")?.clamp(-1.0, 1.0);
    Ok(Controls { steering, throttle: throttle.max(0.0), brake: (-throttle).max(0.0) })
}

/// The Engine.IO open packet the server sends first (python-engineio 3.x's shape).
pub fn open_packet(sid: &str) -> String {
    format!(r#"0{{"sid":"{sid}","upgrades":[],"pingTimeout":60000,"pingInterval":25000}}"#)
}

/// Socket.IO connect to the default namespace.
pub const CONNECT: &str = "40";
/// `manual`, the answer to null telemetry and the watchdog's restart.
pub const MANUAL: &str = r#"42["manual",{}]"#;
/// `telemetry` with `null`.
pub const NULL_TELEMETRY: &str = r#"42["telemetry",null]"#;

/// The pong answering a ping with `payload`.
pub fn pong(payload: &str) -> String {
    format!("3{payload}")
}

/// A `steer` event: steering clamped to -1..1, brake sent as negative throttle. Values are JSON
/// strings in plain decimal (the Term 1 sim parses strings and dies on numbers), or JSON
/// numbers when `numeric` (the Term 2 sims want numbers).
pub fn steer(controls: Controls, numeric: bool) -> String {
    let c = controls.clamped();
    let throttle = if c.brake > 0.0 { -c.brake } else { c.throttle };
    // Rust's Display never uses an exponent, so `float.Parse` in any culture with `.` reads it.
    let (s, t) = (plain(c.steering), plain(throttle));
    if numeric {
        format!(r#"42["steer",{{"steering_angle":{s},"throttle":{t}}}]"#)
    } else {
        format!(r#"42["steer",{{"steering_angle":"{s}","throttle":"{t}"}}]"#)
    }
}

/// At most 6 decimals, no trailing zeros, never `-0`.
fn plain(v: f64) -> String {
    let v = (v * 1e6).round() / 1e6;
    let v = if v == 0.0 { 0.0 } else { v };
    format!("{v}")
}

/// A `telemetry` event as the Unity client writes it: N4 strings and base64 JPEG.
pub fn telemetry(t: &Telemetry) -> String {
    let image = base64::engine::general_purpose::STANDARD.encode(&t.jpeg);
    format!(
        r#"42["telemetry",{{"steering_angle":"{:.4}","throttle":"{:.4}","speed":"{:.4}","image":"{image}"}}]"#,
        t.steering_deg, t.throttle, t.speed_mph
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const JPEG_B64: &str = "/9j/4AAQSkZJRgABAQAAAQABAAD/2wBDAAgGBgcG";

    #[test]
    fn the_drive_py_trace_parses() {
        assert_eq!(
            parse(r#"0{"sid":"4f1c0a","upgrades":[],"pingTimeout":60000,"pingInterval":25000}"#),
            Ok(Packet::Open("4f1c0a".into()))
        );
        assert_eq!(parse("40"), Ok(Packet::Connect));
        assert_eq!(parse("2"), Ok(Packet::Ping(String::new())));
        let t = format!(
            r#"42["telemetry",{{"steering_angle":"-1.2500","throttle":"0.2000","speed":"9.8765","image":"{JPEG_B64}"}}]"#
        );
        let Ok(Packet::Telemetry(t)) = parse(&t) else { panic!("{t}") };
        assert_eq!((t.steering_deg, t.throttle, t.speed_mph), (-1.25, 0.2, 9.8765));
        assert_eq!(t.steering(), -0.05);
        assert_eq!(&t.jpeg[..3], &[0xFF, 0xD8, 0xFF]);
        assert_eq!(parse(NULL_TELEMETRY), Ok(Packet::ManualTelemetry));
        assert_eq!(
            parse(r#"42["steer",{"steering_angle":"-0.0372937805","throttle":"0.2"}]"#),
            Ok(Packet::Steer(Controls { steering: -0.037_293_780_5, throttle: 0.2, brake: 0.0 }))
        );
        assert_eq!(parse(r#"42["manual",{}]"#), Ok(Packet::Manual));
        assert_eq!(parse(r#"42["manual"]"#), Ok(Packet::Manual));
        assert_eq!(parse(r#"42/ns,7["reset",{}]"#), Ok(Packet::Other("reset".into())));
    }

    #[test]
    fn culture_and_number_quirks_are_read() {
        let msg = |s: &str| {
            format!(
                r#"42["telemetry",{{"steering_angle":"{s}","throttle":"0,5000","speed":1.5e1,"image":"{JPEG_B64}"}}]"#
            )
        };
        let Ok(Packet::Telemetry(t)) = parse(&msg("-0,0000")) else { panic!() };
        assert_eq!((t.steering_deg, t.throttle, t.speed_mph), (0.0, 0.5, 15.0));
        let Ok(Packet::Telemetry(t)) = parse(&msg("1.2E+01")) else { panic!() };
        assert_eq!(t.steering_deg, 12.0);
    }

    #[test]
    fn steer_is_strings_in_plain_decimal_with_brake_as_negative_throttle() {
        let s = steer(Controls { steering: 1.7, throttle: 0.3, brake: 0.0 }, false);
        assert_eq!(s, r#"42["steer",{"steering_angle":"1","throttle":"0.3"}]"#);
        let s = steer(Controls { steering: -0.000_000_1, throttle: 0.0, brake: 0.5 }, false);
        assert_eq!(s, r#"42["steer",{"steering_angle":"0","throttle":"-0.5"}]"#);
        let s = steer(Controls { steering: f64::NAN, throttle: 0.123_456_789, brake: 0.0 }, true);
        assert_eq!(s, r#"42["steer",{"steering_angle":0,"throttle":0.123457}]"#);
        assert_eq!(
            parse(&s),
            Ok(Packet::Steer(Controls { steering: 0.0, throttle: 0.123_457, brake: 0.0 }))
        );
    }

    #[test]
    fn telemetry_round_trips_in_the_unity_format() {
        let t = Telemetry {
            steering_deg: -3.5,
            throttle: 0.25,
            speed_mph: 30.0,
            jpeg: vec![0xFF, 0xD8, 0xFF, 0xE0, 1, 2].into(),
        };
        let text = telemetry(&t);
        assert!(text.starts_with(r#"42["telemetry",{"steering_angle":"-3.5000","throttle":"0.2500","speed":"30.0000","image":"/9j/"#), "{text}");
        assert_eq!(parse(&text), Ok(Packet::Telemetry(Box::new(t))));
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        for bad in [
            "",
            "x",
            "4",
            "49",
            "42",
            "42[",
            "42{}",
            "42[1,2]",
            r#"42["telemetry",5]"#,
            r#"42["telemetry",{"steering_angle":"a","throttle":"0","speed":"0","image":"/9j/"}]"#,
            r#"42["telemetry",{"steering_angle":"0","throttle":"0","speed":"0"}]"#,
            r#"42["telemetry",{"steering_angle":"0","throttle":"0","speed":"0","image":"!!"}]"#,
            r#"42["telemetry",{"steering_angle":"0","throttle":"0","speed":"0","image":"AAAA"}]"#,
            r#"42["steer",{"throttle":"0"}]"#,
            r#"42["telemetry",{"steering_angle":"NaN","throttle":"0","speed":"0","image":"/9j/"}]"#,
            "0{}",
            "0not json",
        ] {
            assert!(parse(bad).is_err(), "{bad:?} should be rejected");
        }
    }
}
