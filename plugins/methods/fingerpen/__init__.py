"""The FingerPen handwriting study (thesis ch. 5, §5.4): stimuli, virtual writers, metrics, questionnaire, tables."""
