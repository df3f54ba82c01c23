"""A user controller that takes 8 ms a call (over the 5 ms limit)."""

import time


class SlowController:
    def reset(self):
        pass

    def run(self, **kwargs):
        time.sleep(0.008)
        return [0.0, 0.0, 0.0, 4.905]


def make_controller():
    return SlowController(), "slow"
