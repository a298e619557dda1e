"""Drop repeated inline <script>s from every page.

Sphinx before 8.2 adds extensions' inline scripts twice (sphinx-doc/sphinx#13402); in this book
the second ``const THEBE_JS_URL`` is a SyntaxError on every page, which the browser test reports.
"""


def _unique_scripts(app, pagename, templatename, context, doctree):
    seen, unique = set(), []
    for js in context.get("script_files", []):
        key = (str(js.filename or ""), tuple(sorted(js.attributes.items())))
        if key not in seen:
            seen.add(key)
            unique.append(js)
    context["script_files"] = unique


def setup(app):
    app.connect("html-page-context", _unique_scripts, priority=999)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
