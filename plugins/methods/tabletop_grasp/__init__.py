"""The ch. 1 tabletop grasp (thesis §1.3): plan on a depth image, align the soft hand by its CS, execute, judge."""
