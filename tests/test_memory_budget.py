"""memory.MemoryBudget: one least-recently-used order over several LruCaches, in bytes; the
entries of the frame in progress kept until it ends; each cache's own limits still hold."""

from __future__ import annotations

from wgpu_shade.memory import LruCache, MemoryBudget


def _two(budget: int) -> tuple[MemoryBudget, LruCache, LruCache, list]:
    gone: list = []
    a = LruCache("a", None, None, on_evict=lambda k, v: gone.append(("a", k)))
    b = LruCache("b", None, None, on_evict=lambda k, v: gone.append(("b", k)))
    m = MemoryBudget("m", budget)
    m.track(a, b)
    return m, a, b, gone


def test_the_entry_used_longest_ago_goes_whichever_cache_holds_it():
    m, a, b, gone = _two(100)
    a.put(1, "a1", 40)
    b.put(1, "b1", 40)
    a.get(1)  # a1 is now more recent than b1
    b.put(2, "b2", 40)  # 120 > 100: b1 goes (the oldest use), not a1
    assert gone == [("b", 1)] and m.nbytes == 80 and m.evictions == 1
    a.put(2, "a2", 30)  # 110: a1 (used before b2) goes
    assert gone[-1] == ("a", 1) and m.nbytes == 70
    assert m.describe() == {"bytes": 70, "entries": 2, "max_bytes": 100, "max_entries": None,
                            "evictions": 2}


def test_the_frame_in_progress_keeps_what_it_uses_until_it_ends():
    m, a, b, gone = _two(50)
    a.put("old", 1, 30)
    m.begin_frame()
    a.get("old")  # used by this frame
    b.put("new", 2, 40)  # over, but both are this frame's
    assert gone == [] and m.nbytes == 70
    m.end_frame()  # now the budget holds: the older use goes
    assert gone == [("a", "old")] and m.nbytes == 40


def test_the_caches_own_limits_still_hold_and_none_is_no_budget():
    m, a, b, gone = _two(None)
    for k in range(5):
        a.put(k, k, 1 << 30)
    assert len(a) == 5 and not gone  # no overall budget
    c = LruCache("c", None, 2)
    MemoryBudget("n", 1 << 40).track(c)
    for k in range(4):
        c.put(k, k, 1)
    assert len(c) == 2 and c.evictions == 2
