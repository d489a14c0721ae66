"""Robot messages reach every reader once and in order while the tick keeps publishing."""

from __future__ import annotations

import sys
import threading

from rtde_emu.controller.controller import Controller
from rtde_emu.physics.kinematic_plant import KinematicPlant
from rtde_emu.state import MessageKind

CHATTY = """def chatty():
  i = 0
  while True:
    j = 0
    while j < 20:
      textmsg(i)
      i = i + 1
      j = j + 1
    end
    sync()
  end
end
"""


def test_a_reader_draining_while_the_tick_publishes_misses_no_message() -> None:
    # the servers drain in their own thread, beside the tick that appends: every text the
    # program printed must come out once, in order (a slice counted from a sequence number
    # read before the copy of the backlog once skipped one)
    c = Controller(KinematicPlant())
    c.load_script(CHATTY)
    stop = threading.Event()

    def ticks() -> None:
        while not stop.is_set():
            c.tick()

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as possible: the race is narrow
    worker = threading.Thread(target=ticks)
    worker.start()
    seen: list[str] = []
    last = 0
    try:
        while len(seen) < 8000:
            for m in c.drain_messages(last):
                last = m.seq
                if m.kind is MessageKind.TEXT:
                    seen.append(m.text)
    finally:
        stop.set()
        worker.join()
        sys.setswitchinterval(old)
    assert seen == [str(i) for i in range(len(seen))]
