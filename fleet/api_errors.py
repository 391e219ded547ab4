"""One shape for the farmer API's errors: {"error": ..., "field": ...}."""

from rest_framework.views import exception_handler as drf_handler

from fleet.refused import Refused


def exception_handler(exc, context):
    if isinstance(exc, Refused):
        from rest_framework.exceptions import ValidationError

        exc = ValidationError({"error": exc.message, "field": exc.field})
    response = drf_handler(exc, context)
    if response is not None and isinstance(response.data, dict) and "error" not in response.data:
        detail = response.data.get("detail")
        if detail is not None:
            response.data = {"error": str(detail)}
        else:
            field, messages = next(iter(response.data.items()))
            message = messages[0] if isinstance(messages, list) and messages else messages
            response.data = {
                "error": f"{field}: {message}",
                "field": field,
                "problems": response.data,
            }
    return response
