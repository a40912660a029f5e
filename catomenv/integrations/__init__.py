"""Recipes for third-party training frameworks; each module imports its framework lazily
and needs its extra (:mod:`.rllib`: ``pip install 'catomenv[rllib]'``). Nothing else in
catomenv imports them."""
