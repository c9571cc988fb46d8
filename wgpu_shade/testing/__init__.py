"""Rendering tests for other projects' CI: the pytest plugin (``pytest_plugin``, registered as
the ``pytest11`` entry point ``wgpu_shade``), the image comparison it states (``compare``) and
its offline HTML report of failures (``report``).  A front end: it uses only the public API.
docs/guides/pytest-plugin.md shows a user's test file and the flags."""
