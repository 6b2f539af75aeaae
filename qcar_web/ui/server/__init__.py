"""The server side: the Flask app's hardening, caches, background jobs, the rooms store, the
address students reach, and Dash's request format."""
