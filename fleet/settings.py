"""Settings for the farm fleet manager, read from the environment.

Two shapes: the embedded default (SQLite in WAL mode, in-memory channel layer,
jobs in-process) that `make demo` and `make test` use with no servers, and
production (PostgreSQL, Redis for channels, cache and Celery) chosen simply by
setting DATABASE_URL and REDIS_URL.
"""

import sys
from pathlib import Path
from typing import Any

import dj_database_url
import leaflet
from django.utils.translation import gettext_noop

from fleet.env import (
    BadSetting,
    env_bool,
    env_float,
    env_int,
    env_list,
    env_str,
    env_url,
    strong_secret,
)

BASE_DIR = Path(__file__).resolve().parent.parent
VAR_DIR = Path(env_str("FLEET_VAR_DIR", str(BASE_DIR / "var")) or "")

# demo and dev run without a secret; anything else must be given one. The tests, and
# mypy's Django plugin reading these settings, are the test profile unless told.
_CHECKING = "pytest" in sys.modules or "mypy" in sys.modules
PROFILE = env_str("FLEET_PROFILE", "test" if _CHECKING else "production")
if PROFILE not in {"production", "demo", "dev", "test"}:
    raise BadSetting(f"FLEET_PROFILE={PROFILE!r}: expected production, demo, dev or test")
_relaxed = PROFILE != "production"

SECRET_KEY = env_str("SECRET_KEY", "insecure-dev-key-not-for-production" if _relaxed else None)
if not SECRET_KEY:
    raise BadSetting("SECRET_KEY is required (or set FLEET_PROFILE=dev for a development run)")
DEBUG = env_bool("DEBUG", False)
if not _relaxed:
    # A production server that shows tracebacks and settings to anyone, or signs
    # sessions with a guessable key, is refused at start-up rather than run.
    if DEBUG:
        raise BadSetting(
            "DEBUG is refused in production (FLEET_PROFILE=production): an error page would "
            "show every visitor the settings and code; unset DEBUG"
        )
    strong_secret("SECRET_KEY", SECRET_KEY)
ALLOWED_HOSTS = env_list("ALLOWED_HOSTS", ["127.0.0.1", "localhost", "testserver"])
CSRF_TRUSTED_ORIGINS = env_list("CSRF_TRUSTED_ORIGINS", [])
# Behind the TLS-terminating reverse proxy (deploy/nginx): trust its X-Forwarded-Proto,
# so Django knows the browser spoke HTTPS (CSRF origin checks, secure cookies), send
# plain HTTP on to HTTPS, and tell browsers to use nothing else (HSTS). Every one can
# be turned off by its variable; `manage.py check --deploy` then says what it costs.
if env_bool("BEHIND_TLS_PROXY", False):
    SECURE_PROXY_SSL_HEADER = ("HTTP_X_FORWARDED_PROTO", "https")
    SESSION_COOKIE_SECURE = CSRF_COOKIE_SECURE = True
    SECURE_SSL_REDIRECT = env_bool("SECURE_SSL_REDIRECT", True)
    SECURE_HSTS_SECONDS = env_int("SECURE_HSTS_SECONDS", 365 * 24 * 3600, 0)
    SECURE_HSTS_INCLUDE_SUBDOMAINS = env_bool("SECURE_HSTS_INCLUDE_SUBDOMAINS", True)
    SECURE_HSTS_PRELOAD = env_bool("SECURE_HSTS_PRELOAD", True)

INSTALLED_APPS = [
    "django.contrib.admin",
    "django.contrib.auth",
    "django.contrib.contenttypes",
    "django.contrib.sessions",
    "django.contrib.messages",
    "django.contrib.staticfiles",
    "rest_framework",
    "drf_spectacular",
    "drf_spectacular_sidecar",
    "channels",
    "axes",
    "fleet",
    "vehicles",
    "tasks",
]

MIDDLEWARE = [
    "django.middleware.security.SecurityMiddleware",
    # Static files straight from the process: one server without a proxy is a whole
    # deployment (compressed, and cached for a year under their hashed names).
    "whitenoise.middleware.WhiteNoiseMiddleware",
    "django.contrib.sessions.middleware.SessionMiddleware",
    # The farmer's language: the picker's cookie, else what the browser asks for.
    "django.middleware.locale.LocaleMiddleware",
    "django.middleware.common.CommonMiddleware",
    "django.middleware.csrf.CsrfViewMiddleware",
    "django.contrib.auth.middleware.AuthenticationMiddleware",
    "django.contrib.messages.middleware.MessageMiddleware",
    "django.middleware.clickjacking.XFrameOptionsMiddleware",
    "axes.middleware.AxesMiddleware",  # last: it turns a lock-out into its answer
]

ROOT_URLCONF = "fleet.urls"
ASGI_APPLICATION = "fleet.asgi.application"
WSGI_APPLICATION = "fleet.wsgi.application"

TEMPLATES = [
    {
        "BACKEND": "django.template.backends.django.DjangoTemplates",
        "DIRS": [BASE_DIR / "templates"],
        "APP_DIRS": True,
        "OPTIONS": {
            "context_processors": [
                "django.template.context_processors.request",
                "django.contrib.auth.context_processors.auth",
                "django.template.context_processors.i18n",
                "django.contrib.messages.context_processors.messages",
            ],
        },
    },
]


def _database() -> dj_database_url.DBConfig:
    url = env_url("DATABASE_URL", ("sqlite", "postgres", "postgresql"))
    if url is None:
        VAR_DIR.mkdir(parents=True, exist_ok=True)
        url = f"sqlite:///{VAR_DIR / 'fleet.sqlite3'}"
    # Under ASGI every request runs its sync code in a thread of its own, so persistent
    # connections (CONN_MAX_AGE) would pile up, one per dead thread; PostgreSQL gets a
    # connection pool shared by all threads instead.
    config = dj_database_url.parse(url, conn_max_age=0)
    if config["ENGINE"].endswith("postgresql"):
        options = config.setdefault("OPTIONS", {})
        options["pool"] = {
            "min_size": 1,
            "max_size": env_int("DB_POOL_SIZE", 8, 1),
            "timeout": 10,
        }
        # The report path's statements are prepared once per connection and bound by
        # the server (fleet/rows.py), the ORM's still bound on the client as Django
        # does by default. Django turns preparing off for poolers in transaction mode;
        # this connects straight to PostgreSQL (a pgbouncer needs 1.21 or later).
        options["prepare_threshold"] = 5
    if config["ENGINE"].endswith("sqlite3"):
        # WAL lets the map read while reports write; IMMEDIATE avoids the
        # lock-upgrade deadlock two concurrent writers hit in DEFERRED mode.
        # FULL: a commit is on the disk before it is answered. An agent deletes the
        # samples the server acknowledged, so with NORMAL a power cut of the farm's
        # PC (WAL not yet synced) lost them for good. The report writers commit in
        # groups, so the flush is paid once per group (BENCHMARKS.md).
        # A 64 MB page cache: with SQLite's 2 MB default a growing telemetry table's
        # index pages fell out of it, and batched reports slowed by a third within a
        # minute of load (bench/).
        pragmas = [
            "journal_mode=WAL",
            "synchronous=FULL",
            f"cache_size=-{64 * 1024}",
        ]
        config["OPTIONS"] = {
            "init_command": "; ".join(f"PRAGMA {pragma}" for pragma in pragmas) + ";",
            "transaction_mode": "IMMEDIATE",
            "timeout": 20,
        }
        config["CONN_MAX_AGE"] = 0
    return config


DATABASES = {"default": _database()}
DEFAULT_AUTO_FIELD = "django.db.models.BigAutoField"

REDIS_URL = env_url("REDIS_URL", ("redis", "rediss"))
if REDIS_URL:
    CHANNEL_LAYERS = {
        "default": {
            "BACKEND": "channels_redis.core.RedisChannelLayer",
            "CONFIG": {"hosts": [REDIS_URL], "capacity": 1000, "expiry": 10},
        }
    }
    CACHES = {
        "default": {"BACKEND": "django.core.cache.backends.redis.RedisCache", "LOCATION": REDIS_URL}
    }
else:
    CHANNEL_LAYERS = {"default": {"BACKEND": "channels.layers.InMemoryChannelLayer"}}
    CACHES = {"default": {"BACKEND": "django.core.cache.backends.locmem.LocMemCache"}}

# Celery: Redis in production; without it the same jobs run in-process.
CELERY_BROKER_URL = REDIS_URL or "memory://"
CELERY_RESULT_BACKEND = None
# The suite runs jobs in-process too, except the tests that start a real worker.
CELERY_TASK_ALWAYS_EAGER = not REDIS_URL or PROFILE == "test"
CELERY_TASK_EAGER_PROPAGATES = True
CELERY_TASK_SERIALIZER = "json"
CELERY_ACCEPT_CONTENT = ["json"]
CELERY_TASK_TIME_LIMIT = 300
CELERY_TASK_SOFT_TIME_LIMIT = 240
CELERY_TIMEZONE = "UTC"
# Quick jobs (liveness, e-mail) never wait behind a long coverage plan: two queues.
CELERY_TASK_DEFAULT_QUEUE = env_str("CELERY_QUEUE", "fleet")
CELERY_HEAVY_QUEUE = f"{CELERY_TASK_DEFAULT_QUEUE}.heavy"
CELERY_TASK_ROUTES = {"tasks.jobs.*": {"queue": CELERY_HEAVY_QUEUE}}
CELERY_TASK_ACKS_LATE = True
CELERY_WORKER_PREFETCH_MULTIPLIER = 1
CELERY_BROKER_CONNECTION_RETRY_ON_STARTUP = True
# Jobs are sent after a report's data committed: with Redis gone, give up within about
# a second (logged by fleet.jobs.send_on_commit) instead of holding the vehicle's answer.
CELERY_TASK_PUBLISH_RETRY_POLICY = {
    "max_retries": 2,
    "interval_start": 0,
    "interval_step": 0.2,
    "interval_max": 0.5,
}

AUTH_PASSWORD_VALIDATORS = [
    {"NAME": "django.contrib.auth.password_validation.MinimumLengthValidator"},
    {"NAME": "django.contrib.auth.password_validation.CommonPasswordValidator"},
]
if PROFILE == "test":
    # Fast hashing for the suite's throwaway users; never outside tests.
    PASSWORD_HASHERS = ["django.contrib.auth.hashers.MD5PasswordHasher"]
# Log-in throttling (django-axes): after LOGIN_FAILURE_LIMIT wrong passwords for one
# name from one address, that name cannot log in from there for LOGIN_LOCKOUT_MINUTES,
# even with the right password. By name and address together, so nobody can lock the
# farmer out from elsewhere. `manage.py axes_reset_username NAME` lifts it early.
AUTHENTICATION_BACKENDS = [
    "axes.backends.AxesStandaloneBackend",
    "django.contrib.auth.backends.ModelBackend",
]
AXES_FAILURE_LIMIT = env_int("LOGIN_FAILURE_LIMIT", 10, 1)
AXES_COOLOFF_TIME = env_float("LOGIN_LOCKOUT_MINUTES", 15.0, 1.0) / 60.0  # hours
AXES_LOCKOUT_PARAMETERS = [["username", "ip_address"]]
AXES_RESET_ON_SUCCESS = True
AXES_LOCKOUT_CALLABLE = "fleet.lockout.locked_out"
AXES_VERBOSE = False
LOGIN_URL = "login"
LOGIN_REDIRECT_URL = "home"
LOGOUT_REDIRECT_URL = "login"

# English and Norwegian Bokmål, complete (tests/test_translations.py checks it); a
# browser that asks for Norwegian ("no", "nn") gets Bokmål, the only Norwegian here.
LANGUAGE_CODE = "en"
LANGUAGES = [("en", "English"), ("nb", "Norsk bokmål")]
LOCALE_PATHS = [BASE_DIR / "locale"]
LANGUAGE_COOKIE_NAME = "fleet_language"
LANGUAGE_COOKIE_AGE = 365 * 24 * 3600
TIME_ZONE = "UTC"  # the wire's and the database's; pages show the farm's own clock:
FARM_TIME_ZONE = env_str("FARM_TIME_ZONE", "Europe/Oslo") or "Europe/Oslo"
USE_I18N = True
USE_TZ = True

STATIC_URL = "static/"
# Leaflet and Leaflet.draw come from the django-leaflet package's static files. Only
# the files: its app would pull in GeoDjango (GDAL), which the fleet does not need.
STATICFILES_DIRS = [BASE_DIR / "static", Path(leaflet.__file__).parent / "static"]
STATIC_ROOT = VAR_DIR / "static"
STORAGES = {
    "default": {"BACKEND": "django.core.files.storage.FileSystemStorage"},
    # Production serves what collectstatic made: hashed names, compressed. The
    # other profiles serve the source folders as they are, with no collectstatic.
    "staticfiles": {
        "BACKEND": "fleet.static.HashedStaticFiles"
        if not _relaxed
        else "django.contrib.staticfiles.storage.StaticFilesStorage"
    },
}
WHITENOISE_USE_FINDERS = _relaxed
if _relaxed:
    STATIC_ROOT.mkdir(parents=True, exist_ok=True)  # WhiteNoise looks there too
MEDIA_ROOT = VAR_DIR / "media"

REST_FRAMEWORK = {
    "DEFAULT_AUTHENTICATION_CLASSES": [
        "rest_framework.authentication.SessionAuthentication",
    ],
    "DEFAULT_PERMISSION_CLASSES": ["rest_framework.permissions.IsAuthenticated"],
    "DEFAULT_SCHEMA_CLASS": "drf_spectacular.openapi.AutoSchema",
    "DEFAULT_PAGINATION_CLASS": "fleet.query.BoundedPagination",
    "PAGE_SIZE": 100,
    "EXCEPTION_HANDLER": "fleet.api_errors.exception_handler",
}
SPECTACULAR_SETTINGS = {
    "TITLE": "Farm fleet manager API",
    "DESCRIPTION": "The farmer's API (/api/v1/) and the vehicles' agent protocol (/api/agent/v1/).",
    "VERSION": "1",
    "SERVE_INCLUDE_SCHEMA": False,
    "SWAGGER_UI_DIST": "SIDECAR",
    "SWAGGER_UI_FAVICON_HREF": "SIDECAR",
    "REDOC_DIST": "SIDECAR",
    "COMPONENT_SPLIT_REQUEST": True,
    # The agent protocol is not REST framework views: written in by hand.
    "POSTPROCESSING_HOOKS": [
        "drf_spectacular.hooks.postprocess_schema_enums",
        "vehicles.agent.schema.add_agent_api",
    ],
    "ENUM_NAME_OVERRIDES": {
        "VehicleKindEnum": "vehicles.commands.Kind",
        "CommandKindEnum": "vehicles.commands.Command",
        "PlaceKindEnum": "fleet.models.PlaceKind",
        "EventKindEnum": "vehicles.models.EventKind",
    },
}

# Map: base layers the farmer can pick; the page works with no tiles at all.
LEAFLET_CONFIG: dict[str, Any] = {
    "DEFAULT_CENTER": (60.8707, 10.6108),
    "DEFAULT_ZOOM": 15,
    "TILES": [
        (
            gettext_noop("Street map"),
            env_str("MAP_STREET_TILES", "https://tile.openstreetmap.org/{z}/{x}/{y}.png"),
            {"attribution": "© OpenStreetMap contributors", "maxZoom": 19},
        ),
        (
            gettext_noop("Aerial"),
            env_str(
                "MAP_AERIAL_TILES",
                "https://server.arcgisonline.com/ArcGIS/rest/services/"
                "World_Imagery/MapServer/tile/{z}/{y}/{x}",
            ),
            {"attribution": "Imagery © Esri", "maxZoom": 19},
        ),
    ],
}

# The fleet's own knobs.
OFFLINE_AFTER = env_float("OFFLINE_AFTER", 5.0, 0.5)
REPORT_INTERVAL_IDLE = env_float("REPORT_INTERVAL_IDLE", 1.0, 0.05)
REPORT_INTERVAL_MOVING = env_float("REPORT_INTERVAL_MOVING", 0.2, 0.05)
DIRECTIVE_TTL = env_float("DIRECTIVE_TTL", 600.0, 1.0)
# A command the farmer asks to wait for an offline vehicle gives up after this.
OFFLINE_COMMAND_WAIT = env_float("OFFLINE_COMMAND_WAIT", 60.0, 1.0)
TASK_LEASE = env_float("TASK_LEASE", 10.0, 1.0)
BATTERY_LOW = env_float("BATTERY_LOW", 25.0, 0.0)
BATTERY_TARGET = env_float("BATTERY_TARGET", 90.0, 0.0)
MAX_SAMPLES_PER_REPORT = env_int("MAX_SAMPLES_PER_REPORT", 500, 1)
MAX_SAMPLE_AGE_DAYS = env_float("MAX_SAMPLE_AGE_DAYS", 30.0, 0.0)
MAX_SAMPLE_FUTURE_S = env_float("MAX_SAMPLE_FUTURE_S", 300.0, 0.0)
# Agent reports are written by threads the process keeps, in groups
# (vehicles/agent/writer.py), under every profile, the tests' too. Off only to
# measure what the writer saves (bench/).
AGENT_DB_THREAD = env_bool("AGENT_DB_THREAD", True)
# The live map (fleet/live_feed.py): a vehicle's or task's state goes out at most
# once per LIVE_MIN_INTERVAL (a vehicle at 5-10 Hz passes, a faster one is thinned),
# and each browser gets one frame per LIVE_TICK with every change. A message waits
# up to one tick: 20 ms kept the live p99 at 100 vehicles x 5 Hz near 30 ms, where
# 50 ms gave 57-69 ms (BENCHMARKS.md), for 2 % more of a core with 20 maps open.
LIVE_MIN_INTERVAL = env_float("LIVE_MIN_INTERVAL", 0.1, 0.0)
LIVE_TICK = env_float("LIVE_TICK", 0.02, 0.0)
TELEMETRY_RAW_DAYS = env_float("TELEMETRY_RAW_DAYS", 14.0, 0.0)
# Whole months of telemetry kept before the month under way (0: every season kept).
# On PostgreSQL an older month's partition is dropped whole (vehicles/partitions.py).
TELEMETRY_KEEP_MONTHS = env_int("TELEMETRY_KEEP_MONTHS", 0, 0)
# Events: a condition that clears must stay clear this long before it is announced
# (back online, charging finished) or may fire again, so a flapping link is one pair.
EVENT_SETTLE = env_float("EVENT_SETTLE", 30.0, 0.0)
BATTERY_LOW_BAND = env_float("BATTERY_LOW_BAND", 5.0, 0.0)
LIVENESS_SWEEP_INTERVAL = env_float("LIVENESS_SWEEP_INTERVAL", 1.0, 0.1)
UPLOAD_MAX_BYTES = env_int("UPLOAD_MAX_BYTES", 10 * 1024 * 1024, 1)
UPLOAD_MAX_POINTS = env_int("UPLOAD_MAX_POINTS", 100_000, 2)
UPLOAD_MAX_JUMP_M = env_float("UPLOAD_MAX_JUMP_M", 500.0, 1.0)
CAMERA_MAX_BYTES = env_int("CAMERA_MAX_BYTES", 2 * 1024 * 1024, 1)
# Request bodies by route, refused with 413 before anything reads them (fleet/body_limit.py).
PAGE_BODY_MAX_BYTES = env_int("PAGE_BODY_MAX_BYTES", 64 * 1024, 1024)
API_BODY_MAX_BYTES = env_int("API_BODY_MAX_BYTES", 1024 * 1024, 1024)
# 500 samples with the most extras a sample may carry (4 KiB each) come to 2.2 MB.
AGENT_REPORT_MAX_BYTES = env_int("AGENT_REPORT_MAX_BYTES", 4 * 1024 * 1024, 1024)
UPLOAD_BODY_MAX_BYTES = UPLOAD_MAX_BYTES + 64 * 1024  # the file and its multipart envelope
# Coverage planning's bounds (tasks/coverage.py): a plan over one is refused, naming it.
# A plan in a request is smaller and shorter; a larger one runs as a job.
COVERAGE_MAX_AREA_HA = env_float("COVERAGE_MAX_AREA_HA", 1000.0, 1.0)
COVERAGE_MAX_SWATHS = env_int("COVERAGE_MAX_SWATHS", 1000, 1)
COVERAGE_REQUEST_MAX_SWATHS = env_int("COVERAGE_REQUEST_MAX_SWATHS", 300, 1)
COVERAGE_MAX_DISTANCE_KM = env_float("COVERAGE_MAX_DISTANCE_KM", 20.0, 0.1)
COVERAGE_JOB_TIME_LIMIT_S = env_float("COVERAGE_JOB_TIME_LIMIT_S", 120.0, 0.0)
COVERAGE_REQUEST_TIME_LIMIT_S = env_float("COVERAGE_REQUEST_TIME_LIMIT_S", 15.0, 0.0)
DATA_UPLOAD_MAX_MEMORY_SIZE = UPLOAD_MAX_BYTES + 1024 * 1024

EMAIL_BACKEND = env_str("EMAIL_BACKEND", "django.core.mail.backends.console.EmailBackend")
EMAIL_HOST = env_str("EMAIL_HOST", "localhost")
EMAIL_PORT = env_int("EMAIL_PORT", 25, 1)
DEFAULT_FROM_EMAIL = env_str("DEFAULT_FROM_EMAIL", "fleet@localhost")

LOGGING = {
    "version": 1,
    "disable_existing_loggers": False,
    "handlers": {"console": {"class": "logging.StreamHandler"}},
    "root": {"handlers": ["console"], "level": env_str("LOG_LEVEL", "WARNING")},
}
