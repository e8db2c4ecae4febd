//! A page of one tenant's sessions, newest first: what `GET /v1/sessions` asks of a
//! store ([`SessionStore::list`](super::SessionStore::list)).
//!
//! Sessions are ordered by creation time, then id, both descending; a cursor is the
//! position of the last session of a page, and the next page starts strictly after
//! it. So a page never repeats a session, and a session created a millisecond or
//! more after a page was read appears on no later page (it sorts before the cursor).

use std::time::SystemTime;

use super::error::SessionId;

/// The position of a session in the order of a listing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct ListCursor {
    /// Creation time, ms since the Unix epoch.
    pub created_ms: u64,
    pub id: SessionId,
}

impl ListCursor {
    /// The cursor as it goes on the wire: `{created_ms}-{id}`, opaque to clients.
    pub fn encode(&self) -> String {
        format!("{}-{}", self.created_ms, self.id.hyphenated())
    }

    /// A cursor [`ListCursor::encode`] wrote, or `None`.
    pub fn decode(text: &str) -> Option<Self> {
        let (ms, id) = text.split_once('-')?;
        if ms.is_empty() || !ms.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let id = SessionId::parse_str(id).ok()?;
        // Only the canonical spelling, so that one position has one cursor.
        let cursor = Self {
            created_ms: ms.parse().ok()?,
            id,
        };
        (cursor.encode() == text).then_some(cursor)
    }

    /// Whether a session at `self` comes after `cursor` in a listing (is older).
    pub fn is_after(&self, cursor: &Self) -> bool {
        self < cursor
    }
}

/// Which page: at most `limit` sessions after `after` (from the newest: `None`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ListPage {
    /// Most sessions on the page.
    pub limit: usize,
    /// Where the previous page ended.
    pub after: Option<ListCursor>,
}

/// One session of a listing.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionSummary {
    /// The session's id.
    pub id: SessionId,
    /// When it was created (wall clock, ms resolution).
    pub created: SystemTime,
    /// When the session expires unless it is used before.
    pub expires: SystemTime,
    /// Observations applied so far.
    pub steps: u64,
    /// The client's `step` of the last observation applied; `None` before the first.
    pub last_step: Option<u64>,
}

impl SessionSummary {
    /// This session's position in a listing.
    pub fn cursor(&self) -> ListCursor {
        ListCursor {
            created_ms: super::record::unix_ms(self.created),
            id: self.id,
        }
    }
}

/// A page of sessions, newest first, and whether more follow it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Listing {
    pub sessions: Vec<SessionSummary>,
    pub more: bool,
}

impl Listing {
    /// The page `page` of `sessions` (in any order): sorts them, skips those up to
    /// the cursor, keeps `limit`.
    pub fn page_of(mut sessions: Vec<SessionSummary>, page: ListPage) -> Self {
        if let Some(after) = page.after {
            sessions.retain(|s| s.cursor().is_after(&after));
        }
        sessions.sort_unstable_by_key(|s| std::cmp::Reverse(s.cursor()));
        let more = sessions.len() > page.limit;
        sessions.truncate(page.limit);
        Self { sessions, more }
    }
}
