//! The Donkey simulator's wire format (sdsandbox, the Unity simulator behind gym-donkeycar):
//! JSON objects over TCP, each with a `msg_type`. The simulator ends each of its messages with
//! a newline; clients (gym-donkeycar's `SDClient`) write theirs back to back without one, so a
//! reader takes whole objects from the stream, whatever separates them. Clients write numbers
//! as strings (`"steering": "0.25"`); the simulator writes numbers as numbers, with a comma as
//! the decimal separator when it runs in a French or German locale (`"speed":1,25`), which
//! [`fix_comma_decimals`] repairs as gym-donkeycar does.

use serde_json::{Map, Value, json};

/// Largest message taken from a peer, and the most bytes buffered waiting for one to end:
/// clients' messages are a few hundred bytes, the simulator's telemetry a few tens of kB.
pub const MAX_MESSAGE_BYTES: usize = 256 << 10;

/// What a client asks of the simulator.
#[derive(Debug, Clone, PartialEq)]
pub enum ClientMessage {
    /// `get_scene_names`: which scenes (here: tracks) can be loaded.
    GetSceneNames,
    /// `load_scene`: load one and put a car on it.
    LoadScene(String),
    /// `control`: steering -1..1 (positive right), throttle -1..1 (negative: reverse), brake.
    Control {
        /// Steering.
        steering: f64,
        /// Throttle.
        throttle: f64,
        /// Brake, 0..1.
        brake: f64,
    },
    /// `reset_car`: back to the start.
    ResetCar,
    /// `exit_scene`: back to scene selection.
    ExitScene,
    /// `car_config`, `cam_config`, `racer_info` and the like: accepted, not applied.
    Config(String),
    /// Anything else, by its `msg_type`.
    Unknown(String),
}

/// Why bytes are not a message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct WireError(pub String);

/// Takes the whole messages at the front of `buffer` (a peer's bytes so far), leaving an
/// incomplete last one there. Bytes that cannot start a JSON object are an error, as is a
/// buffer past [`MAX_MESSAGE_BYTES`] without a whole message in it.
pub fn take_messages(buffer: &mut Vec<u8>) -> Result<Vec<Map<String, Value>>, WireError> {
    let mut messages = Vec::new();
    let mut stream = serde_json::Deserializer::from_slice(buffer).into_iter::<Value>();
    let mut consumed = 0;
    let result = loop {
        match stream.next() {
            Some(Ok(Value::Object(map))) => {
                consumed = stream.byte_offset();
                messages.push(map);
            }
            Some(Ok(other)) => {
                break Err(WireError(format!("a message is {other}, not an object")));
            }
            Some(Err(e)) if e.is_eof() => break Ok(()),
            Some(Err(e)) => break Err(WireError(format!("not JSON: {e}"))),
            None => break Ok(()),
        }
    };
    buffer.drain(..consumed);
    let blank = buffer.iter().take_while(|b| b.is_ascii_whitespace()).count();
    buffer.drain(..blank);
    result?;
    if buffer.len() > MAX_MESSAGE_BYTES {
        return Err(WireError(format!(
            "{} bytes without a whole message (at most {MAX_MESSAGE_BYTES})",
            buffer.len()
        )));
    }
    Ok(messages)
}

/// A number a client sent as a string or as a number; gym-donkeycar sends `str(float)`.
fn number(message: &Map<String, Value>, key: &str) -> Result<f64, WireError> {
    let value = message.get(key);
    let parsed = match value {
        Some(Value::String(s)) => s.trim().replace(',', ".").parse::<f64>().ok(),
        Some(Value::Number(n)) => n.as_f64(),
        None => Some(0.0),
        _ => None,
    };
    parsed.filter(|x| x.is_finite()).ok_or_else(|| {
        WireError(format!("`{key}` is {}, not a number", value.unwrap_or(&Value::Null)))
    })
}

/// Reads a client's message.
pub fn client_message(message: &Map<String, Value>) -> Result<ClientMessage, WireError> {
    let kind = message
        .get("msg_type")
        .and_then(Value::as_str)
        .ok_or_else(|| WireError("a message without a `msg_type`".into()))?;
    Ok(match kind {
        "get_scene_names" => ClientMessage::GetSceneNames,
        "load_scene" => ClientMessage::LoadScene(
            message
                .get("scene_name")
                .and_then(Value::as_str)
                .ok_or_else(|| WireError("`load_scene` without a `scene_name`".into()))?
                .to_owned(),
        ),
        "control" => ClientMessage::Control {
            steering: number(message, "steering")?.clamp(-1.0, 1.0),
            throttle: number(message, "throttle")?.clamp(-1.0, 1.0),
            brake: number(message, "brake")?.clamp(0.0, 1.0),
        },
        "reset_car" => ClientMessage::ResetCar,
        "exit_scene" => ClientMessage::ExitScene,
        "car_config" | "cam_config" | "cam_config_b" | "lidar_config" | "racer_info"
        | "connected" | "regen_road" => ClientMessage::Config(kind.to_owned()),
        other => ClientMessage::Unknown(other.to_owned()),
    })
}

/// One message as the simulator writes it: compact JSON and a newline.
pub fn line(message: &Value) -> String {
    let mut text = message.to_string();
    text.push('\n');
    text
}

/// `scene_selection_ready`: the simulator waits for a scene to be chosen.
pub fn scene_selection_ready() -> String {
    line(&json!({ "msg_type": "scene_selection_ready", "loaded": "1" }))
}

/// `scene_names`: the scenes that can be loaded.
pub fn scene_names(names: &[&str]) -> String {
    line(&json!({ "msg_type": "scene_names", "scene_names": names }))
}

/// `car_loaded`: a car stands on the loaded scene and telemetry follows.
pub fn car_loaded() -> String {
    line(&json!({ "msg_type": "car_loaded" }))
}

/// `cross_start`: the car crossed the start line, ending a lap of `lap_time` seconds.
pub fn cross_start(lap_time: f64) -> String {
    line(&json!({ "msg_type": "cross_start", "lap_time": lap_time }))
}

/// Repairs numbers written with a comma as the decimal separator (`"speed":1,25,` or at the
/// end of an object), as gym-donkeycar's `replace_float_notation` does: only a bare number
/// right after a key is touched, never a string's contents.
pub fn fix_comma_decimals(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut copied = 0;
    let mut i = 1;
    while i < bytes.len() {
        // `":` ends a key; a number written with commas may follow. Every index used to slice
        // is at an ASCII byte, so the slices stay whole characters.
        if bytes[i] == b':' && bytes[i - 1] == b'"' {
            let start = i + 1;
            let mut end = start;
            while end < bytes.len()
                && matches!(bytes[end], b'0'..=b'9' | b'-' | b'E' | b'e' | b',' | b'.')
            {
                end += 1;
            }
            // `1,25,"next"`: the last comma separates members; one before it is a decimal.
            let number = &text[start..end];
            let digits = match number.strip_suffix(',') {
                Some(digits) if bytes.get(end) == Some(&b'"') => digits,
                _ => number,
            };
            if digits.matches(',').count() == 1 && !digits.contains('.') {
                out.push_str(&text[copied..start]);
                out.push_str(&digits.replace(',', "."));
                copied = start + digits.len();
            }
            i = end.max(i + 1);
            continue;
        }
        i += 1;
    }
    out.push_str(&text[copied..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_taken_whole_with_or_without_newlines_and_a_partial_one_waits() {
        let mut buffer = br#"{"msg_type":"get_scene_names"}{"msg_type":"control","steering":"0.25","throttle":"0.5","brake":"0.0"}
{"msg_type":"load_sc"#
            .to_vec();
        let messages = take_messages(&mut buffer).unwrap();
        assert_eq!(messages.len(), 2);
        assert_eq!(client_message(&messages[0]).unwrap(), ClientMessage::GetSceneNames);
        assert_eq!(
            client_message(&messages[1]).unwrap(),
            ClientMessage::Control { steering: 0.25, throttle: 0.5, brake: 0.0 }
        );
        assert_eq!(buffer, br#"{"msg_type":"load_sc"#);
        buffer.extend_from_slice(br#"ene","scene_name":"lake"}"#);
        let messages = take_messages(&mut buffer).unwrap();
        assert_eq!(client_message(&messages[0]).unwrap(), ClientMessage::LoadScene("lake".into()));
        assert!(buffer.is_empty());
    }

    #[test]
    fn bad_messages_are_errors_that_say_why() {
        let mut garbage = b"hello".to_vec();
        assert!(take_messages(&mut garbage).unwrap_err().0.contains("not JSON"));
        let mut endless = b"{\"msg_type\": \"".to_vec();
        endless.extend(std::iter::repeat_n(b'a', MAX_MESSAGE_BYTES + 1));
        assert!(take_messages(&mut endless).unwrap_err().0.contains("without a whole message"));
        let control = serde_json::from_str(r#"{"msg_type":"control","steering":"left"}"#).unwrap();
        assert!(client_message(&control).unwrap_err().0.contains("`steering`"));
        let nameless = serde_json::from_str(r#"{"steering":"0.1"}"#).unwrap();
        assert!(client_message(&nameless).is_err());
    }

    #[test]
    fn comma_decimals_are_repaired_and_strings_left_alone() {
        let sim = r#"{"msg_type":"telemetry","steering_angle":-0,25,"speed":1,5,"hit":"none","cte":0,125}"#;
        let fixed = fix_comma_decimals(sim);
        let value: Value = serde_json::from_str(&fixed).unwrap();
        assert_eq!(value["steering_angle"], -0.25);
        assert_eq!(value["speed"], 1.5);
        assert_eq!(value["cte"], 0.125);
        assert_eq!(value["hit"], "none");
        let clean = r#"{"a":1,"b":"x,y","c":2.5,"d":"é:1,5"}"#;
        assert_eq!(fix_comma_decimals(clean), clean);
    }
}
