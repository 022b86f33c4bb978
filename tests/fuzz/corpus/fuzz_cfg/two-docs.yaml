loop: {period_ms: nan}
---
x: 1
