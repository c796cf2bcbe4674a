# Sphinx configuration of the companion book (`make book`, built by book/build.py into build/book).
# Sphinx with myst-nb reads the executed notebooks as they are (nothing is run) and the Markdown
# docs; MathJax comes from the sphinx-mathjax-offline package, so the site needs no network.
project = "ergoshort: What a Comfortable World, again"
author = "the ergoshort authors"
extensions = ["myst_nb", "sphinx-mathjax-offline"]
nb_execution_mode = "off"                 # the notebooks were executed by `make figures`
nb_ipywidgets_js = {}                      # no widget manager from a CDN: widgets are static here
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3                   # the docs link to each other's sections by anchor
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "figures/*.md"]          # figures/ holds the tables the docs link to
html_theme = "alabaster"                   # Sphinx's own theme: no web fonts, nothing fetched
html_theme_options = {"font_family": "sans-serif", "head_font_family": "sans-serif", "page_width": "1100px"}
html_title = "ergoshort"
suppress_warnings = ["myst.header", "mystnb.unknown_mime_type", "misc.highlighting_failure"]
nb_render_markdown_format = "myst"         # markdown outputs (Table 1) rendered with tables, not as CommonMark
copyright = "2026, the ergoshort authors"
html_show_sourcelink = False
html_static_path = ["_static"]
html_css_files = ["ergoshort.css"]          # outputs wrap; tables fit the page
html_js_files = ["ergoshort.js"]            # figures open at full size
