"""The application: main window, menus, settings, workers and the command line."""
