"""Recorded flights (thesis chapter 6): the multiple-shooting flight replay (``model``), the same
replay as system files on the fmpy master (``replay``) and the candidates and rule (``rule``)."""
