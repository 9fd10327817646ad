"""The third stage: a finished run's files read back (:mod:`.data`) and drawn (:mod:`.figures`) into pages
(:mod:`.pages`) that end in a verdict (:mod:`.verdict`); :mod:`.compare` sets several runs side by side. Imports
:mod:`study.campaign` and :mod:`study.common`, never the execution: the report reads what a run wrote."""
