"""Listing sessions (`list_sessions`, `iter_sessions`) against the real server:
pages of `limit` chained by `next_cursor`, newest first, every session once, with
its step count; a bad `limit` is a 422 naming it."""

import asyncio

import pytest

from coax_client import ApiError, AsyncClient, SessionList

from test_client import obs


def test_iter_sessions_walks_every_page_newest_first_with_step_counts(client, velocity_config):
    made = [client.create_session(velocity_config).id for _ in range(5)]
    for k in range(3):
        client.observe(made[1], obs(k))
    first = client.list_sessions(limit=2)
    assert isinstance(first, SessionList) and len(first.sessions) == 2 and first.next_cursor
    listed = list(client.iter_sessions(limit=2))
    ids = [s.id for s in listed]
    assert len(ids) == len(set(ids))
    mine = [s for s in listed if s.id in made]
    # Newest first (sessions made in the same millisecond may come in any order).
    assert {s.id for s in mine} == set(made)
    assert [s.created for s in listed] == sorted((s.created for s in listed), reverse=True)
    assert mine[-1].created <= mine[0].created
    counts = {s.id: (s.steps, s.last_step) for s in mine}
    assert counts[made[1]] == (3, 2) and counts[made[0]] == (0, None)
    assert ids[:2] == [s.id for s in first.sessions]
    for session in made:
        client.delete_session(session)
    assert not {s.id for s in client.iter_sessions()} & set(made)


def test_a_bad_limit_is_a_422_naming_it(client):
    with pytest.raises(ApiError) as e:
        client.list_sessions(limit=0)
    assert e.value.status == 422 and [f.field for f in e.value.errors] == ["limit"]


def test_the_async_client_lists_every_page(base_url, velocity_config):
    async def scenario():
        async with AsyncClient(base_url) as coax:
            made = [(await coax.create_session(velocity_config)).id for _ in range(3)]
            listed = [s.id async for s in coax.iter_sessions(limit=1)]
            page = await coax.list_sessions(limit=1)
            for session in made:
                await coax.delete_session(session)
            return made, listed, page

    made, listed, page = asyncio.run(scenario())
    assert {s for s in listed if s in made} == set(made) and len(listed) == len(set(listed))
    assert len(page.sessions) == 1 and page.next_cursor is not None
