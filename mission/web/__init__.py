"""The web view of a mission: one self-contained HTML page (the tree, the map, the blackboard, the
events and the transcript, kept in step by a timeline slider), written for any flight recording
(``mission view``, ``mission run --report``) or served live while a mission runs
(``mission run --serve``).

- ``data.ViewBuilder``: the recording's messages, in the order they were written, turned into the
  page's compact data (chunks: statuses delta-encoded per tick, floats rounded, scans packed);
- ``page``: the HTML with its script, style and data inlined;
- ``live``: the live server (standard library ``ThreadingHTTPServer`` on 127.0.0.1, server-sent
  events fed by the recorder).
"""
