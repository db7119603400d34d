"""`sdflang serve`: a local preview page of a scene (docs/serve.md). server.py is the aiohttp
application, protocol.py the WebSocket messages, page/ the page (plain HTML, JS and CSS)."""
