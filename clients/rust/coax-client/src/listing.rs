//! [`Sessions`]: the caller's sessions page after page (`GET /v1/sessions`).

use std::collections::VecDeque;

use crate::wire::SessionListItem;
use crate::{Client, Error};

/// The caller's sessions, newest first, fetched a page at a time by
/// [`next`](Self::next); made by [`Client::sessions`].
#[derive(Debug)]
pub struct Sessions {
    client: Client,
    limit: Option<u32>,
    page: VecDeque<SessionListItem>,
    /// `None` before the first page; then the page's `next_cursor`.
    cursor: Option<Option<String>>,
}

impl Sessions {
    pub(crate) fn new(client: Client, limit: Option<u32>) -> Self {
        Self {
            client,
            limit,
            page: VecDeque::new(),
            cursor: None,
        }
    }

    /// The next session, `None` after the last page's last; an error when a page
    /// could not be fetched (the next call tries that page again).
    pub async fn next(&mut self) -> Option<Result<SessionListItem, Error>> {
        loop {
            if let Some(session) = self.page.pop_front() {
                return Some(Ok(session));
            }
            let cursor = match &self.cursor {
                Some(None) => return None,
                Some(Some(c)) => Some(c.as_str()),
                None => None,
            };
            match self.client.list_sessions(self.limit, cursor).await {
                Ok(list) => {
                    self.page = list.sessions.into();
                    self.cursor = Some(list.next_cursor);
                }
                Err(e) => return Some(Err(e)),
            }
        }
    }

    /// Every remaining session, in order.
    pub async fn collect(mut self) -> Result<Vec<SessionListItem>, Error> {
        let mut all = Vec::new();
        while let Some(session) = self.next().await {
            all.push(session?);
        }
        Ok(all)
    }
}
