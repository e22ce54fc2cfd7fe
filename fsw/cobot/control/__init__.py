"""Pure control math: position, attitude, rate controllers and control allocation."""
