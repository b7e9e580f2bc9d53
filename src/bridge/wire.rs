//! The mbot_bridge protocol's client messages, parsed, and the stock server's error
//! texts (`../shared/docs/mbot-stack-2024.md`, sections 5.2 and 5.4), with no I/O.
//!
//! `type` is a string matched case-insensitively; `init`, `response` and `error` are
//! accepted and ignored; every other failure is one of the stock texts, word for word.

use serde_json::{Map, Value};

/// The prefix of every bad-request error.
const BAD: &str = "Bad MBot request. Ignoring. BadMBotRequestError:";

/// What a client asked.
#[derive(Clone, Debug, PartialEq)]
pub enum ClientMessage {
    /// The latest message on `channel`, as JSON or (`as_bytes`) as its LCM bytes.
    Request {
        /// The channel.
        channel: String,
        /// Reply with the LCM payload in a binary frame.
        as_bytes: bool,
    },
    /// Publish `data` as a `dtype` message on `channel` (no reply on success).
    Publish {
        /// The channel.
        channel: String,
        /// The type's name (`twist2D_t` or `mbot_lcm_msgs.twist2D_t`).
        dtype: String,
        /// Field values by name.
        data: Map<String, Value>,
    },
    /// Push every later message on `channel`.
    Subscribe(String),
    /// Close this connection (the stock server's answer to an unsubscribe).
    Unsubscribe(String),
    /// `init`, `response` or `error`: nothing to do.
    Ignored,
}

/// Parses one text frame; `Err` is the stock error text to send back.
pub fn parse(text: &str) -> Result<ClientMessage, String> {
    let value: Value = serde_json::from_str(text)
        .map_err(|_| format!("{BAD} Message is not valid JSON: \"{text}\""))?;
    let Some(obj) = value.as_object() else {
        return Err(format!(
            "{BAD} JSON request does not have a type attribute."
        ));
    };
    let kind = match obj.get("type") {
        None => {
            return Err(format!(
                "{BAD} JSON request does not have a type attribute."
            ));
        }
        Some(Value::String(s)) => s.to_ascii_lowercase(),
        Some(other) => return Err(format!("{BAD} Invalid request type: \"{other}\"")),
    };
    if matches!(kind.as_str(), "init" | "response" | "error") {
        return Ok(ClientMessage::Ignored);
    }
    if !matches!(
        kind.as_str(),
        "request" | "publish" | "subscribe" | "unsubscribe"
    ) {
        let shown = obj.get("type").and_then(Value::as_str).unwrap_or_default();
        return Err(format!("{BAD} Invalid request type: \"{shown}\""));
    }
    let channel = match obj.get("channel") {
        Some(Value::String(c)) => c.clone(),
        Some(other) => other.to_string(),
        None => {
            return Err(format!(
                "{BAD} JSON request does not have a channel attribute."
            ));
        }
    };
    Ok(match kind.as_str() {
        "request" => ClientMessage::Request {
            channel,
            as_bytes: obj.get("as_bytes").is_some_and(truthy),
        },
        "publish" => {
            let (Some(Value::Object(data)), Some(dtype)) = (obj.get("data"), obj.get("dtype"))
            else {
                return Err(format!(
                    "{BAD} Publish was requested but data or data type is missing."
                ));
            };
            let dtype = match dtype {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            ClientMessage::Publish {
                channel,
                dtype,
                data: data.clone(),
            }
        }
        "subscribe" => ClientMessage::Subscribe(channel),
        _ => ClientMessage::Unsubscribe(channel),
    })
}

/// Python's truth of a JSON value (the stock server tests `as_bytes` with `if`).
fn truthy(v: &Value) -> bool {
    match v {
        Value::Null => false,
        Value::Bool(b) => *b,
        Value::Number(n) => n.as_f64().is_some_and(|f| f != 0.0),
        Value::String(s) => !s.is_empty(),
        Value::Array(a) => !a.is_empty(),
        Value::Object(o) => !o.is_empty(),
    }
}

/// The stock server's error texts for requests and subscriptions.
pub mod errors {
    /// A request on a channel never seen.
    pub fn no_channel(ch: &str) -> String {
        format!("Bad MBot request. No channel: {ch}")
    }
    /// A request on a channel whose message was dropped (old) or not yet received.
    pub fn no_data(ch: &str) -> String {
        format!("No data on channel: {ch}")
    }
    /// A request on a channel whose latest message is older than the old-data limit.
    pub fn old(ch: &str) -> String {
        format!("Data on channel {ch} is old.")
    }
    /// A subscription to a channel never seen.
    pub fn subscribe_no_channel(ch: &str) -> String {
        format!("Bad subscribe request. No channel: {ch}")
    }
    /// An unsubscribe from a channel never seen.
    pub fn unsubscribe_no_channel(ch: &str) -> String {
        format!("Bad unsubscribe request. No channel: {ch}")
    }
    /// A publish of a type the bridge does not know.
    pub fn bad_dtype(dtype: &str, data_repr: &str, why: &str) -> String {
        format!(
            "Bad MBot publish. Bad message type ({dtype}) or data (\"{data_repr}\"). \
             AttributeError: Could not parse dtype {dtype}: {why}"
        )
    }
}

/// `value` as Python's `repr` prints the dict the stock server decoded it into (for
/// the bad-dtype error).
pub fn py_repr(value: &Value) -> String {
    match value {
        Value::Null => "None".into(),
        Value::Bool(true) => "True".into(),
        Value::Bool(false) => "False".into(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => format!("'{}'", s.replace('\\', "\\\\").replace('\'', "\\'")),
        Value::Array(a) => format!("[{}]", a.iter().map(py_repr).collect::<Vec<_>>().join(", ")),
        Value::Object(o) => format!(
            "{{{}}}",
            o.iter()
                .map(|(k, v)| format!("{}: {}", py_repr(&Value::String(k.clone())), py_repr(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The JSON text of a response: `{"type":"response","channel":..,"dtype":..,"data":..}`
/// in the stock key order, `data` already serialized.
pub fn response(channel: &str, dtype: &str, data_json: &str) -> String {
    format!(
        r#"{{"type":"response","channel":{},"dtype":{},"data":{data_json}}}"#,
        Value::String(channel.into()),
        Value::String(dtype.into())
    )
}

/// The JSON text of an error: `{"type":"error","data":..}`.
pub fn error(text: &str) -> String {
    format!(
        r#"{{"type":"error","data":{}}}"#,
        Value::String(text.into())
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clients_messages_parse() {
        assert_eq!(
            parse(r#"{"type":"request","channel":"SLAM_MAP"}"#),
            Ok(ClientMessage::Request {
                channel: "SLAM_MAP".into(),
                as_bytes: false
            })
        );
        assert_eq!(
            parse(
                r#"{"type":"REQUEST","channel":"MBOT_ODOMETRY","dtype":"pose2D_t","as_bytes":true}"#
            ),
            Ok(ClientMessage::Request {
                channel: "MBOT_ODOMETRY".into(),
                as_bytes: true
            })
        );
        assert_eq!(
            parse(r#"{"type":"subscribe","channel":"SLAM_POSE"}"#),
            Ok(ClientMessage::Subscribe("SLAM_POSE".into()))
        );
        let p = parse(
            r#"{"type":"publish","channel":"MBOT_VEL_CMD","dtype":"twist2D_t","data":{"vx":0.5,"vy":0,"wz":0}}"#,
        );
        let Ok(ClientMessage::Publish {
            channel,
            dtype,
            data,
        }) = p
        else {
            panic!("{p:?}")
        };
        assert_eq!(
            (channel.as_str(), dtype.as_str()),
            ("MBOT_VEL_CMD", "twist2D_t")
        );
        assert_eq!(data["vx"], 0.5);
        assert_eq!(parse(r#"{"type":"init"}"#), Ok(ClientMessage::Ignored));
    }

    #[test]
    fn bad_messages_get_the_stock_texts() {
        let e = |t| parse(t).unwrap_err();
        assert_eq!(
            e("nope"),
            "Bad MBot request. Ignoring. BadMBotRequestError: Message is not valid JSON: \"nope\""
        );
        assert_eq!(
            e(r#"{"channel":"X"}"#),
            "Bad MBot request. Ignoring. BadMBotRequestError: JSON request does not have a type attribute."
        );
        assert_eq!(
            e(r#"{"type":"fetch","channel":"X"}"#),
            "Bad MBot request. Ignoring. BadMBotRequestError: Invalid request type: \"fetch\""
        );
        assert!(e(r#"{"type":0,"channel":"X"}"#).contains("Invalid request type"));
        assert_eq!(
            e(r#"{"type":"request"}"#),
            "Bad MBot request. Ignoring. BadMBotRequestError: JSON request does not have a channel attribute."
        );
        assert_eq!(
            e(r#"{"type":"publish","channel":"X","data":{}}"#),
            "Bad MBot request. Ignoring. BadMBotRequestError: Publish was requested but data or data type is missing."
        );
    }

    #[test]
    fn replies_keep_the_stock_key_order() {
        assert_eq!(
            response("HOSTNAME", "", r#""mbot-test""#),
            r#"{"type":"response","channel":"HOSTNAME","dtype":"","data":"mbot-test"}"#
        );
        assert_eq!(error("a \"b\""), r#"{"type":"error","data":"a \"b\""}"#);
        let v: Value =
            serde_json::from_str(r#"{"vx":0.5,"name":"it's","ok":true,"n":null}"#).unwrap();
        assert_eq!(
            py_repr(&v),
            r#"{'n': None, 'name': 'it\'s', 'ok': True, 'vx': 0.5}"#
        );
    }
}
