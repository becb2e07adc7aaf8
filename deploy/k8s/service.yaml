# One address for all replicas: any of them answers every request.
apiVersion: v1
kind: Service
metadata:
  name: ehatune
  labels:
    app.kubernetes.io/name: ehatune
spec:
  selector:
    app.kubernetes.io/name: ehatune
  ports:
    - name: http
      port: 80
      targetPort: http
