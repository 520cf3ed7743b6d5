"""The application: main window, menus, settings, workers and the command line."""

from sonardesk.core.process_memory import keep_memory_returnable

keep_memory_returnable()       # the window and every command hold pings for hours: freed ones go back
