"""Training the learned release methods from a dataset (needs scikit-learn, the
``train`` extra; the trained model runs with numpy only)."""

from handover_sim.training.examples import Examples, build_examples
from handover_sim.training.fit import COLLECTOR_OF, train

__all__ = ["COLLECTOR_OF", "Examples", "build_examples", "train"]
