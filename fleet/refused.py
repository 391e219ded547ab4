"""A farmer's request that the domain refuses, answered by the farmer API as a 400
of one shape (fleet/api_errors.py). On the ground floor, so that the API's error
handler and every app's services share it without reaching into each other."""


class Refused(Exception):
    """The command cannot be given: `field` names the parameter, `message` says why."""

    def __init__(self, message: str, field: str = "kind") -> None:
        super().__init__(message)
        self.message = message
        self.field = field
