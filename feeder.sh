i=0
while [ $i -lt 400 ] && ! grep -q ' running' 'tty.txt' 2>/dev/null; do sleep 0.05; i=$((i+1)); done
sleep 0.3
printf '\003'
i=0
while [ $i -lt 400 ] && ! grep -q 'Cancel job' 'tty.txt'; do sleep 0.05; i=$((i+1)); done
printf 'n\n'
