"""A user controller that answers NaN."""


class NonFiniteController:
    def reset(self):
        pass

    def run(self, **kwargs):
        return [0.0, float("nan"), 0.0, 4.905]


def make_controller():
    return NonFiniteController(), "nan"
