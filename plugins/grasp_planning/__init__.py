"""Parallel-jaw grasp planning on depth images (thesis §1.2, §1.3; Dex-Net 2.0 defaults in facts.md).

``camera`` holds the pinhole camera model and the grasp records shared by the planner, the ch. 1
tabletop world's depth camera and the ch. 1 grasp method. ``sampler`` (antipodal candidates, the jaws
closing on a line), ``quality`` (analytic robust quality), ``gqcnn`` (an optional GQ-CNN from a local
weights file), ``gmm`` and ``planner`` (the cross-entropy method, ``plan_grasp``) plan; ``align`` gives
the actual width, the closure and the hand's wrist pose; ``command`` and ``plot`` are
``softlab cs plan-grasp``; ``synthetic`` draws exact depth images of simple shapes. See
docs/ch1_grasp_planning.md.
"""
