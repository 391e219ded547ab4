"""Typed readers for settings that come from the environment.

A bad value stops start-up with a message that names the variable, so a
mistyped deployment fails loudly instead of running with a surprise default.
"""

import os


class BadSetting(Exception):
    """An environment variable holds a value the program cannot use."""


def env_str(name: str, default: str | None = None) -> str | None:
    value = os.environ.get(name)
    return default if value is None or value == "" else value


def env_bool(name: str, default: bool) -> bool:
    value = env_str(name)
    if value is None:
        return default
    lowered = value.strip().lower()
    if lowered in {"1", "true", "yes", "on"}:
        return True
    if lowered in {"0", "false", "no", "off"}:
        return False
    raise BadSetting(f"{name}={value!r}: expected true/false (1/0, yes/no, on/off)")


def env_float(name: str, default: float, minimum: float | None = None) -> float:
    value = env_str(name)
    if value is None:
        return default
    try:
        number = float(value)
    except ValueError:
        raise BadSetting(f"{name}={value!r}: expected a number") from None
    if number != number or (minimum is not None and number < minimum):
        raise BadSetting(f"{name}={value!r}: expected a number of at least {minimum}")
    return number


def env_int(name: str, default: int, minimum: int | None = None) -> int:
    value = env_str(name)
    if value is None:
        return default
    try:
        number = int(value)
    except ValueError:
        raise BadSetting(f"{name}={value!r}: expected a whole number") from None
    if minimum is not None and number < minimum:
        raise BadSetting(f"{name}={value!r}: expected a whole number of at least {minimum}")
    return number


def env_list(name: str, default: list[str]) -> list[str]:
    value = env_str(name)
    if value is None:
        return default
    return [item.strip() for item in value.split(",") if item.strip()]


def env_url(name: str, schemes: tuple[str, ...]) -> str | None:
    value = env_str(name)
    if value is None:
        return None
    scheme = value.split("://", 1)[0] if "://" in value else ""
    if scheme not in schemes:
        raise BadSetting(f"{name}={value!r}: expected a URL starting with one of {schemes}")
    return value


# Keys that have been in this repository or its docs, or are placeholders people keep.
KNOWN_WEAK_SECRETS = {
    "insecure-dev-key-not-for-production",
    "change-me-to-50-random-characters",
    "changeme",
    "secret",
}
SECRET_MIN_LENGTH = 50  # as Django's own check --deploy asks


def strong_secret(name: str, value: str) -> str:
    """`value` if it is fit to sign sessions in production; otherwise BadSetting naming `name`."""
    how = 'make one with: python -c "import secrets; print(secrets.token_urlsafe(50))"'
    if value in KNOWN_WEAK_SECRETS or value.startswith("django-insecure-"):
        raise BadSetting(f"{name} is a well-known placeholder, refused in production; {how}")
    if len(value) < SECRET_MIN_LENGTH or len(set(value)) < 5:
        raise BadSetting(
            f"{name} is too weak for production ({len(value)} characters, "
            f"{len(set(value))} different): at least {SECRET_MIN_LENGTH} characters "
            f"and 5 different; {how}"
        )
    return value
