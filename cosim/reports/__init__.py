"""What the model is checked and documented with, each a command of ``uuv-cosim``.

* ``derivation``: every derived and calibrated parameter value (``derive``);
* ``paper``, ``sensitivity``, ``pure_loop``: the runs of the Gen2 paper against its
  numbers, and how far the predictions move under the assumptions (``paper``);
* ``stability`` (the linear analysis) and ``stability_report`` (``stability``);
* ``card_numbers`` (every number the card quotes) and ``modelcard`` (the renderer,
  with all prose in ``modelcard_text/*.md``): ``docs/model.md`` (``modelcard``);
* ``figures``: the documentation's figures that are not the paper's;
* ``checkout``: the source tree the commands that edit files write into.
"""
