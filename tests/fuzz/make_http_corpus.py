#!/usr/bin/env python3
"""Writes the HTTP parser's fuzz seed corpus (tests/fuzz/http_corpus/): raw connections as
http_harness.hpp reads them (a mode byte choosing the piece size, then the bytes): valid
requests of every method, pipelined ones, HTTP/1.0, and the framing errors the parser refuses.
Run from anywhere: python3 tests/fuzz/make_http_corpus.py (it rewrites the directory)."""

import os
import shutil

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "http_corpus")
H = b"Host: x\r\n"


def post(path, body, extra=b""):
    return b"POST %s HTTP/1.1\r\n%sContent-Length: %d\r\n%s\r\n%s" % (path, H, len(body), extra,
                                                                     body)


def main():
    shutil.rmtree(OUT, ignore_errors=True)
    os.makedirs(OUT)
    inner = post(b"/v1/sessions", b'{"dt": 0.1}')
    seeds = {
        "get": b"GET /healthz HTTP/1.1\r\n" + H + b"\r\n",
        "get_query": b"GET /v1/sessions/ab%2Fc/transitions?start=1&limit=%32&x=a+b HTTP/1.1\r\n" + H
                     + b"Accept: */*\r\n\r\n",
        "post": post(b"/v1/sessions/node1-0123456789abcdef/act", b'{"x": [1, 0]}',
                     b"Content-Type: application/json\r\nAuthorization: Bearer t0123456789abcdef\r\n"),
        "methods": b"".join(b"%s /v1/sessions/x HTTP/1.1\r\n%s\r\n" % (m, H)
                            for m in (b"GET", b"HEAD", b"PUT", b"PATCH", b"DELETE", b"OPTIONS")),
        "pipelined": post(b"/a", b"abc") + b"GET /b HTTP/1.1\r\n" + H + b"\r\n" + post(b"/c", b""),
        "http10": b"GET / HTTP/1.0\r\nConnection: keep-alive\r\n\r\nGET / HTTP/1.0\r\n\r\n",
        "expect": post(b"/v1/sessions", b"{}", b"Expect: 100-continue\r\nConnection: close\r\n"),
        "leading_crlf": b"\r\n\r\nGET / HTTP/1.1\r\n" + H + b"\r\n",
        "smuggle_method": b"BREW /v1/sessions HTTP/1.1\r\n" + H +
                          b"Content-Length: %d\r\n\r\n" % len(inner) + inner,
        "smuggle_version": b"GET / HTTP/9.9\r\n" + H + b"\r\n" + inner,
        "cl_cl": b"POST / HTTP/1.1\r\n" + H + b"Content-Length: 3\r\nContent-Length: 40\r\n\r\nabc",
        "cl_te": b"POST / HTTP/1.1\r\n" + H +
                 b"Content-Length: 4\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n",
        "te": b"POST / HTTP/1.1\r\n" + H + b"Transfer-Encoding: chunked\r\n\r\n3\r\nabc\r\n0\r\n\r\n",
        "obs_fold": b"GET / HTTP/1.1\r\n" + H + b"X-A: a\r\n b\r\n\r\n",
        "space_colon": b"GET / HTTP/1.1\r\n" + H + b"Content-Length : 3\r\n\r\nabc",
        "bare_lf": b"GET / HTTP/1.1\n" + H + b"\n",
        "bare_cr": b"GET / HTTP/1.1\r\nX-A: a\rb\r\n" + H + b"\r\n",
        "nul": b"GET /v1/sessions/ab%00cd HTTP/1.1\r\n" + H + b"X-A: a\x00\r\n\r\n",
        "long_uri": b"GET /" + b"a" * 9000 + b" HTTP/1.1\r\n" + H + b"\r\n",
        "flood": b"GET / HTTP/1.1\r\n" + H + b"X-F: y\r\n" * 120 + b"\r\n",
    }
    for name, data in seeds.items():
        for mode in (0, 6):
            with open(os.path.join(OUT, f"{name}_{mode}"), "wb") as f:
                f.write(bytes([mode]) + data)
    print(f"make_http_corpus: {2 * len(seeds)} files in {OUT}")


if __name__ == "__main__":
    main()
