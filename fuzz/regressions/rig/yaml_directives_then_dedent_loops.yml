%YAML:1.0
%TAG ! x
   s:0
 x---
