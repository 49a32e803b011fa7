"""``discus-jax explore``: a local page to move the 14 variables and watch the throw.

* :mod:`~discus_jax.explore.engine` – every call into the library (the one module to re-point)
* :mod:`~discus_jax.explore.server` – the HTTP server and its JSON API (standard library)
* :mod:`~discus_jax.explore.api` – request parsing and error responses
* :mod:`~discus_jax.explore.runfolder` – a ``discus-jax optimize`` run folder, for the front
* :mod:`~discus_jax.explore.labels` – the words the page uses for variables and outputs
* ``static/`` – the page (HTML, JavaScript, CSS) and the vendored plotly.js

See docs/explore.md.
"""
