"""Start, supervise and script a GINKO node graph from Python."""
from ginko_commander.commander import CommanderError, GinkoCommander
from ginko_commander.session import GinkoSession, SessionError

__all__ = ['CommanderError', 'GinkoCommander', 'GinkoSession', 'SessionError']
