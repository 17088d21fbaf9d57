"""RBO Hand 2: a lumped-parameter pneumatic model in MuJoCo and its sim device plugin."""
