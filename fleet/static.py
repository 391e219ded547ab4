"""The static files' storage in production: WhiteNoise's, with ES module imports hashed too.

The pages load one module each (static/js/dashboard.js, ...), which imports the
others by relative path. Rewriting those imports to the hashed names as well
means a browser never mixes an old module with a new one after an upgrade.
"""

from whitenoise.storage import CompressedManifestStaticFilesStorage


class HashedStaticFiles(CompressedManifestStaticFilesStorage):
    support_js_module_import_aggregation = True
