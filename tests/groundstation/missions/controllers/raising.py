"""A user controller that raises on its 50th call (tests: the trial reports it, the batch
goes on)."""


class RaisingController:
    def reset(self):
        self.calls = 0

    def run(self, **kwargs):
        self.calls += 1
        if self.calls == 50:
            raise RuntimeError("the controller gave up")
        return [0.0, 0.0, 0.0, 4.905]


def make_controller():
    c = RaisingController()
    c.reset()
    return c, "raises"
