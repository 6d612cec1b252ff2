"""Connecting to flocd from Python (Debian's python3-grpcio).

    import floc_client
    channel = floc_client.connect("flocd.example:50051", ca_file="ca.pem",
                                  cert_file="client.pem", key_file="client.key",
                                  token=os.environ.get("FLOC_TOKEN"))
    stub = localization_pb2_grpc.LocalizationStub(channel)

The same options as the floc CLI (--tls-ca, --tls-cert/--tls-key, --token;
docs/service.md): TLS when ca_file is given (mutual TLS with cert_file and
key_file), plaintext otherwise (flocd allows that on loopback only unless its
config says allow_plaintext). A token is sent on every call as
"authorization: Bearer <token>". Stubs come from protoc and
grpc_python_plugin over proto/floc/v1 (tests/CMakeLists.txt builds them).
"""
import grpc


class _BearerToken(grpc.UnaryUnaryClientInterceptor, grpc.UnaryStreamClientInterceptor,
                   grpc.StreamUnaryClientInterceptor, grpc.StreamStreamClientInterceptor):
    """Adds the authorization metadata to every call (plaintext channels
    cannot carry grpc's access-token call credentials, so an interceptor)."""

    def __init__(self, token):
        self._metadata = ("authorization", "Bearer " + token)

    def _details(self, details):
        metadata = list(details.metadata or []) + [self._metadata]
        return _CallDetails(details.method, details.timeout, metadata, details.credentials,
                            getattr(details, "wait_for_ready", None),
                            getattr(details, "compression", None))

    def intercept_unary_unary(self, continuation, details, request):
        return continuation(self._details(details), request)

    def intercept_unary_stream(self, continuation, details, request):
        return continuation(self._details(details), request)

    def intercept_stream_unary(self, continuation, details, requests):
        return continuation(self._details(details), requests)

    def intercept_stream_stream(self, continuation, details, requests):
        return continuation(self._details(details), requests)


class _CallDetails(grpc.ClientCallDetails):
    def __init__(self, method, timeout, metadata, credentials, wait_for_ready, compression):
        self.method = method
        self.timeout = timeout
        self.metadata = metadata
        self.credentials = credentials
        self.wait_for_ready = wait_for_ready
        self.compression = compression


def _read(path):
    with open(path, "rb") as f:
        return f.read()


def connect(address, ca_file=None, cert_file=None, key_file=None, token=None):
    """A channel to flocd at 'address' (host:port).

    ca_file: PEM CA that signed the server's certificate (enables TLS).
    cert_file, key_file: PEM client certificate and key, for servers that
    require mutual TLS; both or neither, and only with ca_file.
    token: bearer token for servers with auth; None or "" sends none.
    Raises ValueError for inconsistent options and OSError for unreadable files.
    """
    if (cert_file is None) != (key_file is None):
        raise ValueError("cert_file and key_file go together")
    if cert_file is not None and ca_file is None:
        raise ValueError("a client certificate needs TLS: give ca_file too")
    if ca_file is not None:
        credentials = grpc.ssl_channel_credentials(
            root_certificates=_read(ca_file),
            private_key=_read(key_file) if key_file else None,
            certificate_chain=_read(cert_file) if cert_file else None)
        channel = grpc.secure_channel(address, credentials)
    else:
        channel = grpc.insecure_channel(address)
    if token:
        channel = grpc.intercept_channel(channel, _BearerToken(token))
    return channel
