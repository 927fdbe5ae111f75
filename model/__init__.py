"""GrainGrasp model code: hand models, networks, DCoG optimization, evaluation, data.

Nothing in this package imports ``service`` or reads the environment; configuration is passed in.
"""

__version__ = "0.1.0"
