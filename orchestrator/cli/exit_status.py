"""Exit statuses of every command: 0 done; 1 a run failed (results up to the failure kept);
2 bad input (one line per problem); 130 Ctrl-C; 143 SIGTERM."""

EXIT_OK = 0
EXIT_RUN_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143
