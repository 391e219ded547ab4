"""What is wrong with an uploaded file, and where in it."""


class FileProblem(Exception):
    """A file the product refuses, with the place a farmer can look at.

    `where` is in the file's own terms ("line 7", "row 3", "feature 2",
    "placemark 'Row 4'") so the farmer can open the file and find it; empty
    when the problem is the file as a whole (empty, too big, unknown kind).
    """

    def __init__(self, message: str, where: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.where = where

    def __str__(self) -> str:
        return f"{self.where}: {self.message}" if self.where else self.message

    def as_dict(self) -> dict[str, str]:
        return {"error": self.message, "where": self.where}
