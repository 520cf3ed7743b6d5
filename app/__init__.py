"""The application: main window, menus, settings, workers and the command line."""

from sonardesk.core.process_memory import fix_malloc_thresholds

fix_malloc_thresholds()        # the window and every command hold pings for hours: keep freed ones returnable
