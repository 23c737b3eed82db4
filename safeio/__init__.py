"""What every part of the project shares for files a user gives or gets: the one error type
for bad input (`safeio.errors.InputError`, shown as `error: <message>`, exit code 2) and writes
that never leave half a file (`safeio.atomic`), YAML and JSON included. `envs`, `agents` and
the CLIs all use it; it imports none of them."""
