"""Built-in worlds that more than one chapter uses (none yet).

A world used by one chapter's method lives in that method's package (the ch. 2 magnetic hand, the
ch. 3 gripper table, the ch. 4 transport world); one shared by several chapters moves here, as the
arm, F/T and motion-capture devices moved to ``arms/`` and ``sensors/``. The ch. 1 tabletop (a table,
the objects of Table 1.1, an arm and a wrist F/T) is the first that will.
"""
