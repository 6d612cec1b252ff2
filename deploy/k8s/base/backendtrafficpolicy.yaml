# Envoy Gateway's routing for stateful sessions: a consistent-hash ring on
# the x-floc-session header (the floc clients send it on every call about a
# session, CreateSession with a client-chosen id included), so a session
# stays on its replica and only the sessions of a replica that leaves move.
# Never SourceIP hashing, and no bounded-load hashing (it moves live
# sessions off a busy replica, which loses them). Calls without the header
# (uploads, lists, health) hash the empty value.
# Field names as in Envoy Gateway's v1alpha1 API (schema-checked against
# v1.9.0); `type: Headers` exists since v1.6.0: older releases need
# `type: Header` with `header: {name: x-floc-session}` (deprecated since).
apiVersion: gateway.envoyproxy.io/v1alpha1
kind: BackendTrafficPolicy
metadata:
  name: flocd-sessions
spec:
  targetRefs:
    - group: gateway.networking.k8s.io
      kind: GRPCRoute
      name: flocd
  loadBalancer:
    type: ConsistentHash
    consistentHash:
      type: Headers
      headers:
        - name: x-floc-session
  # A replica that dies leaves the ring on the first failed connection, and
  # a call for one of its sessions is retried on the next replica of the
  # ring (connection failures only: no processed frame is replayed).
  healthCheck:
    passive:
      consecutiveGatewayErrors: 1
      consecutive5XxErrors: 5
      interval: 2s
      baseEjectionTime: 10s
      maxEjectionPercent: 50
  retry:
    numRetries: 2
    retryOn:
      triggers: ["connect-failure", "refused-stream"]
  # A Localize stream lasts as long as the walk: no route timeout (Envoy's
  # default is 15 s), and idle connections live past sessions.idle_timeout_s.
  timeout:
    http:
      requestTimeout: 0s
      connectionIdleTimeout: 3600s
