//! Server-Sent Events as Coax writes them: [`Parser`] turns a stream's bytes into
//! complete events (the WHATWG rules for the fields Coax uses), [`Event`] is one
//! of them with its data decoded.

use crate::wire::{EndEvent, LaggedEvent, ObservationEvent, PlanEvent};

/// One event of a session's stream.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// The session's event number (from 1, +1 per event); `None` on `lagged`, which
    /// is the reader's own.
    pub id: Option<u64>,
    pub data: EventData,
}

/// An event's kind and data.
#[derive(Debug, Clone, PartialEq)]
pub enum EventData {
    /// An applied observation and the belief after it.
    Observation(Box<ObservationEvent>),
    /// A plan answered.
    Plan(Box<PlanEvent>),
    /// The reader fell behind: `skipped` events were dropped for it.
    Lagged(LaggedEvent),
    /// The session is gone; nothing follows.
    End(EndEvent),
    /// A kind this client does not know (a newer server), or data that did not
    /// decode as its kind: the raw `event:` name and `data:` text.
    Other { kind: String, data: String },
}

impl Event {
    fn decode(id: Option<u64>, kind: &str, data: String) -> Self {
        fn typed<T: serde::de::DeserializeOwned>(data: &str) -> Option<T> {
            serde_json::from_str(data).ok()
        }
        let decoded = match kind {
            "observation" => typed(&data).map(|e| EventData::Observation(Box::new(e))),
            "plan" => typed(&data).map(|e| EventData::Plan(Box::new(e))),
            "lagged" => typed(&data).map(EventData::Lagged),
            "end" => typed(&data).map(EventData::End),
            _ => None,
        };
        let data = decoded.unwrap_or_else(|| EventData::Other {
            kind: kind.to_string(),
            data,
        });
        Self { id, data }
    }
}

/// Bytes in, complete events out. An event's id is the one its own block carries,
/// and only a complete block (ended by a blank line) is an event: a block cut off
/// mid-way yields nothing, so a resume after it gets it again. `retry:` (ms) is kept
/// in [`Parser::retry_ms`]; comments (the server's keep-alives) and blocks without
/// data are skipped.
#[derive(Debug, Default)]
pub struct Parser {
    buffer: Vec<u8>,
    kind: String,
    id: Option<String>,
    data: Vec<String>,
    /// The server's `retry:`, ms, once it sent one.
    pub retry_ms: Option<u64>,
}

impl Parser {
    /// Adds `bytes` and returns the events they complete, in order.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Event> {
        self.buffer.extend_from_slice(bytes);
        let mut events = Vec::new();
        while let Some(end) = self.buffer.iter().position(|&b| b == b'\n' || b == b'\r') {
            // A CR at the very end may be the first half of a CRLF: wait for more.
            if self.buffer[end] == b'\r' && end + 1 == self.buffer.len() {
                break;
            }
            let skip = if self.buffer[end] == b'\r' && self.buffer.get(end + 1) == Some(&b'\n') {
                2
            } else {
                1
            };
            let line: Vec<u8> = self.buffer.drain(..end + skip).take(end).collect();
            if let Some(event) = self.line(&String::from_utf8_lossy(&line)) {
                events.push(event);
            }
        }
        events
    }

    /// Forgets a block cut off mid-way (after a dropped connection); keeps `retry`.
    pub fn reset(&mut self) {
        *self = Self {
            retry_ms: self.retry_ms,
            ..Self::default()
        };
    }

    fn line(&mut self, line: &str) -> Option<Event> {
        if line.is_empty() {
            return self.dispatch();
        }
        if line.starts_with(':') {
            return None;
        }
        let (name, value) = line.split_once(':').unwrap_or((line, ""));
        let value = value.strip_prefix(' ').unwrap_or(value);
        match name {
            "event" => self.kind = value.to_string(),
            "data" => self.data.push(value.to_string()),
            "id" if !value.contains('\0') => self.id = Some(value.to_string()),
            "retry" => {
                if let Ok(ms) = value.parse() {
                    self.retry_ms = Some(ms);
                }
            }
            _ => {}
        }
        None
    }

    fn dispatch(&mut self) -> Option<Event> {
        let kind = std::mem::take(&mut self.kind);
        let id = self.id.take();
        let data = std::mem::take(&mut self.data);
        if data.is_empty() {
            return None;
        }
        let kind = if kind.is_empty() { "message" } else { &kind };
        let id = id.and_then(|id| id.parse().ok());
        Some(Event::decode(id, kind, data.join("\n")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_event_split_anywhere_parses_once_and_a_cut_block_yields_nothing() {
        let text = ": keep-alive\n\nretry: 1500\r\nid: 7\nevent: lagged\ndata: {\"skipped\":\ndata: 3}\n\nid: 8\ndata: {";
        for split in 0..text.len() {
            let mut parser = Parser::default();
            let mut events = parser.feed(&text.as_bytes()[..split]);
            events.extend(parser.feed(&text.as_bytes()[split..]));
            assert_eq!(
                events,
                vec![Event {
                    id: Some(7),
                    data: EventData::Lagged(LaggedEvent { skipped: 3 })
                }],
                "split at {split}"
            );
            assert_eq!(parser.retry_ms, Some(1500));
        }
    }
}
