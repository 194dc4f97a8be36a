"""Back-ends of the commands that are not a campaign run: ``avtest structure`` and ``avtest strategy``
(the CLI parses arguments, calls one function here, prints)."""
