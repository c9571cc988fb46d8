# The documentation site: `mkdocs build --strict` (CI: ci/docs.sh) writes site/, offline.
# MkDocs + Material + mkdocstrings: the pages stay plain markdown files under docs/ that GitHub
# shows as they are, the generated parts (scene reference, lecture figures, service reference)
# come from small scripts under docs/gen/ (mkdocs-gen-files), and the API reference from the
# docstrings (mkdocstrings, through griffe: no import-time side effects needed).
site_name: wgpu-shade
site_description: The classic real-time lighting model in WGSL through wgpu-py, measured against a float64 reference
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false  # site/ opens from the file system too: page.html, not page/

theme:
  name: material
  font: false  # no web fonts: the site builds and reads offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

exclude_docs: |
  gen/

plugins:
  - search
  - offline  # Material's: search and navigation work from file:// (no server)
  - gen-files:
      scripts:
        - docs/gen/home.py
        - docs/gen/scene_reference.py
        - docs/gen/lecture.py
        - docs/gen/service_reference.py
        - docs/gen/figures.py
        - docs/gen/cli_reference.py
        - docs/gen/cookbook.py
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions: [docs/gen/griffe_rst.py:SphinxInlineMarkup]
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 2

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

extra_css:
  - assets/extra.css

extra:
  # the offline plugin's worker polyfill, shipped here (it would fetch one from a CDN)
  polyfills:
    - assets/javascripts/iframe-worker-shim.js

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - First steps: guides/first-steps.md
  - Cookbook: cookbook.md
  - The lecture, idea by idea: lecture.md
  - The scene:
      - Shapes, sizes and axes: scene/geometry.md
      - Scene reference: scene/reference.md
  - Guides:
      - Transparency: guides/transparency.md
      - Spectral colour and intensity diagrams: guides/spectral.md
      - Precision, depth and the extremes: guides/precision.md
      - "Trust: long-lived equals fresh": guides/trust.md
      - Textures and assets: guides/textures-assets.md
      - The service: guides/service.md
      - Batch and Ray: guides/batch.md
      - Tuning: guides/tune.md
      - Explorer: guides/explorer.md
      - Startup and scenes of many meshes: guides/startup-and-many-meshes.md
      - The pytest plugin: guides/pytest-plugin.md
      - "Coming from pyrender": guides/pyrender.md
      - "Real world vs OpenGL: the physical reference": guides/truth.md
      - Shadow maps: guides/shadows.md
      - Performance: guides/performance.md
  - Performance and accuracy:
      - Overview and how it was measured: measurements.md
      - Frame speed, quiet rerun: benchmarks/quiet_rerun.md
      - Core frame against a hand-written floor: benchmarks/core.md
      - Before and after the rebuild: benchmarks/before_after.md
      - Speed against accuracy: benchmarks/tradeoff.md
      - Transparency: benchmarks/transparency.md
      - Transparency against pygfx: benchmarks/transparency_peer.md
      - "Transparency: where the time goes": benchmarks/transparency_bisect.md
      - Time to first image: benchmarks/startup.md
      - Many meshes: benchmarks/meshes.md
      - The tuner: benchmarks/tune.md
      - Batch throughput: benchmarks/batch.md
      - "Batch on Ray: 1 to 4 actors": benchmarks/batch_actors.md
      - Spectral colour: benchmarks/spectral.md
      - Service throughput: benchmarks/service.md
      - Differential soak: benchmarks/soak.md
      - "Hardening: after a 504, refusals, the fuzzer": benchmarks/hardening.md
      - "A frame's calls between modules (call_trace)": benchmarks/call_trace.md
      - Shadow maps, per light: benchmarks/shadows.md
      - "A Renderer's memory: the 600-scene soak": benchmarks/memory_soak.md
  - Reference:
      - Python API: reference/api.md
      - batch: reference/batch.md
      - tune: reference/tune.md
      - Command line: reference/cli.md
      - Service (OpenAPI): reference/service.md
  - How it is built:
      - Architecture: ARCHITECTURE.md
      - Notes, tried and dropped: internals.md
