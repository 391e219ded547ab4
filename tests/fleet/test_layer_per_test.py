"""Each test has channel layers of its own, as each server process has one event loop.

On the Redis layer a receive holds channels_redis's per-channel lock until a task on
its loop lets it go. A test that ends while a map's feed is reading (a busy machine,
a test that failed) can close its loop with that task pending; with one layer for
the whole suite every later receive then failed with "bound to a different event
loop" (CI, this round: 21 tests after the one that left it). The two tests run in
this order; the second fails without tests/conftest.py's a_channel_layer_per_test.
"""

import asyncio

import pytest
from channels.layers import get_channel_layer

# Among the live tests, which is where it bit: pytest-django runs the transactional
# tests before the browser tests, whose Playwright keeps an event loop running.
pytestmark = pytest.mark.django_db(transaction=True)
_left_by_the_first_test = []


async def test_a_feed_still_reading_when_its_test_ends():
    layer = get_channel_layer()
    _left_by_the_first_test.append(layer)
    channel = await layer.new_channel()
    for n in range(50):
        await layer.send(channel, {"type": "position", "n": n})
    heard = []

    async def feed():
        while True:
            heard.append(await layer.receive(channel))

    asyncio.get_running_loop().create_task(feed())
    while len(heard) < 3:
        await asyncio.sleep(0.001)
    assert heard[0] == {"type": "position", "n": 0}


async def test_the_next_test_receives_on_a_layer_of_its_own():
    layer = get_channel_layer()
    assert all(layer is not left for left in _left_by_the_first_test)
    channel = await layer.new_channel()
    await layer.send(channel, {"type": "position", "n": 1})
    message = await asyncio.wait_for(layer.receive(channel), 5)
    assert message == {"type": "position", "n": 1}
