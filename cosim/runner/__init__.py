"""Running one scenario: :mod:`.runner` (run, execute), :mod:`.start_values`
(gather -> convert -> check), :mod:`.checks` (the scenario against the system),
:mod:`.results` (RunResult and its provenance) and :mod:`.outputs` (the files a
run leaves: data, plot, summary, manifest)."""
