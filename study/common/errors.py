"""The base of every bad-input error: a command that raises it exits with status 2 and one line, nothing written."""


class CampaignError(ValueError):
    """A campaign file, a run directory or a command's input is unreadable or invalid (the message names the
    file, the key and the allowed values)."""
